"""Work arrays on the stack of a compiled function, and the kernels' floating-point contract.
"""

from __future__ import annotations

import llvmlite.ir

from workbench._numba import cgutils, numba, types


#: The kernels' floating-point contract: a multiply and an add may fuse into one FMA (one rounding
#: instead of two; it halves the latency of the step's chained products). No reassociation and no
#: assumption of finite values: the element laws compare against infinite gaps.
KERNEL_MATH = {"contract"}


@numba.extending.intrinsic
def stack_array(typingctx, n, dtype):
    """A pointer to ``n`` (a literal) items of ``dtype`` on the stack of the compiled function.

    The kernels' work arrays (``numba.carray`` views of it) live on the stack instead of the heap:
    the compiler then knows they alias nothing else and keeps them in registers and vectorizes
    the products over them. Only for arrays that never leave the kernel's body."""
    if not isinstance(n, types.IntegerLiteral) or not isinstance(dtype, types.NumberClass):
        raise numba.core.errors.TypingError("stack_array(n, dtype) takes a literal size and a numpy scalar type")
    item = dtype.instance_type

    def codegen(context, builder, signature, args):
        ty = context.get_value_type(item)
        return builder.bitcast(cgutils.alloca_once(builder, llvmlite.ir.ArrayType(ty, n.literal_value)),
                               ty.as_pointer())
    return types.CPointer(item)(n, dtype), codegen
