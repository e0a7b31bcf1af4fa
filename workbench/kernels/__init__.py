"""The compiled (numba) kernels of the time-domain engines, written out by hand; nothing here allocates
on the heap inside a step, or calls Python.

- :mod:`~workbench.kernels.stack`: stack-allocated work arrays and the floating-point contract;
- :mod:`~workbench.kernels.linalg`: 4 × 4 LU factors and solves, small products and norms;
- :mod:`~workbench.kernels.laws`: the element laws (suspension, tyre) with their tangents, and the
  corner strokes;
- :mod:`~workbench.kernels.statistics`: the statistics streamed per design-realization, a named
  layout (``ST_*``) and its :func:`~workbench.kernels.statistics.decode`;
- :mod:`~workbench.kernels.newton`: the nonlinear car's implicit Newmark step with Newton iterations;
- :mod:`~workbench.kernels.recurrence`: the linear car's Newmark recurrence and the pre-roll search.
"""
