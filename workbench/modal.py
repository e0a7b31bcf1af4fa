"""Modal analysis of the 8-DOF model: natural frequencies and mass-normalised mode shapes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from workbench.errors import NumericalError
from workbench.vehicle import DOF_NAMES, Design, Vehicle, system_matrices


@dataclass(frozen=True)
class ModalResult:
    """Undamped modes of one design.

    Attributes
    ----------
    natural_frequencies : ndarray, shape (8,), Hz, ascending
    mode_shapes : ndarray, shape (8, 8)
        ``mode_shapes[j]`` is mode j over z1..z8, mass-normalised (Φᵀ M Φ = I), signed so that
        its largest-magnitude entry is positive.
    damping_ratios : ndarray, shape (8,)
        Modal damping ratio ζ_j = φ_jᵀ C φ_j / (2 ω_j) of each undamped mode (the diagonal of
        the modal damping matrix; C is not proportional, so this is the classical
        approximation).
    """

    natural_frequencies: np.ndarray
    mode_shapes: np.ndarray
    damping_ratios: np.ndarray

    def to_dict(self) -> dict:
        return {
            "natural_frequencies_hz": self.natural_frequencies.tolist(),
            "mode_shapes": self.mode_shapes.tolist(),
            "damping_ratios": self.damping_ratios.tolist(),
            "dofs": list(DOF_NAMES),
        }


def modal_analysis(design: Design | None = None, vehicle: Vehicle | None = None) -> ModalResult:
    """Solve K φ = ω² M φ for one design (default x_R) with the matrices of the CasADi model."""
    system = system_matrices(design or Design(), vehicle or Vehicle())
    M, C, K = system.M[0], system.C[0], system.K[0]
    omega2, phi = scipy.linalg.eigh(K, M)  # eigh normalises Φᵀ M Φ = I
    if np.any(omega2 <= 0) or not np.all(np.isfinite(omega2)):
        raise NumericalError(f"stiffness matrix is not positive definite for design {system.designs[0].tolist()}")
    shapes = phi.T.copy()
    peak = np.argmax(np.abs(shapes), axis=1)
    shapes *= np.sign(shapes[np.arange(8), peak])[:, None]
    omega = np.sqrt(omega2)
    zeta = np.einsum("ji,ik,jk->j", shapes, C, shapes) / (2.0 * omega)
    return ModalResult(omega / (2.0 * np.pi), shapes, zeta)

