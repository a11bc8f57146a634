"""Euler-Bernoulli beam modes of a flexible link (Chen 2007 sections 2 and 4.2).

A link of length l, flexural rigidity EI and linear density rho deflects as
w(x, t) = sum_k phi_k(x) delta_k(t) (assumed modes). The shapes are the exact free-vibration
modes of the uniform beam under the link's boundary conditions; which ones apply follows
Chen 2007 section 4.2:

* ``"clamped-free"`` when the link's own joint is active (the motor holds the beam root):
  w(0) = w'(0) = 0, w''(l) = w'''(l) = 0, characteristic equation 1 + cos(bl) cosh(bl) = 0.
* ``"pinned-free"`` when the link's own joint is passive (no moment at the root):
  w(0) = w''(0) = 0, w''(l) = w'''(l) = 0, characteristic equation tan(bl) = tanh(bl); its root
  bl = 0 is the rigid rotation about the pin, which the joint angle already describes, so it
  is excluded.

The roots bl are found by a bracketing solver (Brent) on intervals where the characteristic
function changes sign, never typed in; omega_k = (b_k l)^2 sqrt(EI / (rho l^4)).

Deflection w is measured along n = de/dtheta, the in-plane normal of the link's reference
axis pointing towards increasing joint angle. Shapes are normalized per ``normalization``:

* ``"tip"`` (default): phi_k(l) = 1, so delta_k is the tip deflection (m) of mode k and the
  modal mass is int rho phi_k^2 dx (m/4 for every clamped-free mode of a uniform beam).
* ``"mass"``: int rho phi_k^2 dx = 1 kg, so the modal stiffness is omega_k^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ParameterError, StateError
from .parameters import FlexibleLink

Array = NDArray[np.float64]
Boundary = Literal["clamped-free", "pinned-free"]
Normalization = Literal["tip", "mass"]
BOUNDARIES: tuple[Boundary, ...] = ("clamped-free", "pinned-free")
NORMALIZATIONS: tuple[Normalization, ...] = ("tip", "mass")
MAX_MODES = 10


def _brentq() -> Any:
    """scipy.optimize.brentq, imported on first use (scipy.optimize is a slow import and only
    the flexible models need it)."""
    from scipy.optimize import brentq

    return brentq


def check_boundary(boundary: str, where: str = "boundary") -> Boundary:
    """The boundary name, or ParameterError listing the allowed ones."""
    if boundary not in BOUNDARIES:
        raise ParameterError(f"{where} must be one of {list(BOUNDARIES)} (got {boundary!r})")
    return cast(Boundary, boundary)


def boundary_for_joint(passive: bool) -> Boundary:
    """Chen 2007 section 4.2: pinned-free if the link's own joint is passive, else clamped-free."""
    return "pinned-free" if passive else "clamped-free"


def characteristic(boundary: Boundary, bl: ArrayLike) -> Array:
    """Frequency equation of the beam (Chen 2007 section 4.2 boundary conditions), scaled.

    clamped-free: (1 + cos z cosh z) / cosh z = cos z + 1 / cosh z;
    pinned-free: (tan z - tanh z) cos z = sin z - cos z tanh z. Dividing by cosh z (resp.
    multiplying by cos z) keeps the roots and makes the function O(1), so the root finder
    stays well conditioned at high modes.
    """
    z = np.asarray(bl, dtype=float)
    if check_boundary(boundary) == "clamped-free":
        return np.asarray(np.cos(z) + 1.0 / np.cosh(z))
    return np.asarray(np.sin(z) - np.cos(z) * np.tanh(z))


def _bracket(boundary: Boundary, k: int) -> tuple[float, float]:
    # One sign change per interval: clamped-free roots lie in ((k-1) pi, k pi) where cos z
    # sweeps from +-1 to -+1 while 1/cosh z < 1; pinned-free roots (after the excluded z = 0)
    # lie in (k pi, k pi + pi/2) where tan z climbs from 0 through tanh z < 1.
    if boundary == "clamped-free":
        return (k - 1) * math.pi, k * math.pi
    return k * math.pi, k * math.pi + 0.5 * math.pi


def eigenvalues(boundary: Boundary, count: int) -> Array:
    """The first ``count`` roots b_k l of the characteristic equation (Chen 2007 section 4.2)."""
    check_boundary(boundary)
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= MAX_MODES:
        raise ParameterError(f"modes must be an integer in [1, {MAX_MODES}] (got {count!r})")

    def f(z: float) -> float:
        return float(characteristic(boundary, z))

    roots = []
    for k in range(1, count + 1):
        lo, hi = _bracket(boundary, k)
        if f(lo) * f(hi) >= 0.0:     # would mean the bracket reasoning is wrong: fail loudly
            raise ArithmeticError(f"no sign change of the {boundary} equation in [{lo}, {hi}]")
        roots.append(_brentq()(f, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200))
    return np.array(roots)


def mode_shape(boundary: Boundary, bl: float, xi: ArrayLike, derivative: int = 0) -> Array:
    """d^n/dxi^n of the unnormalized mode shape at xi = x / l in [0, 1].

    clamped-free: cosh u - cos u - s (sinh u - sin u), s = (cosh z + cos z)/(sinh z + sin z);
    pinned-free: sin u + g sinh u, g = sin z / sinh z; u = z xi, z = b l (Chen 2007
    section 4.2 boundary conditions). The hyperbolic parts are evaluated as decaying
    exponentials: cosh u - s sinh u is a difference of two numbers of size e^z that cancel to
    O(1), which would lose ~z / ln(10) digits if computed as written.
    """
    z = float(bl)
    u = z * np.asarray(xi, dtype=float)
    n = derivative
    if n < 0 or n > 4:
        raise ParameterError(f"derivative must be in [0, 4] (got {n})")
    sign = (-1.0) ** n
    shift = 0.5 * math.pi * n          # d^n/du^n sin u = sin(u + n pi / 2), same for cos
    ez = math.exp(-z)
    if check_boundary(boundary) == "clamped-free":
        s = (math.cosh(z) + math.cos(z)) / (math.sinh(z) + math.sin(z))
        # cosh u - s sinh u = a e^(u - z) + c e^(-u), with a = (1 - s) e^z / 2 written stably.
        a = (math.sin(z) - math.cos(z) - ez) / (1.0 - ez * ez + 2.0 * math.sin(z) * ez)
        c = 0.5 * (1.0 + s)
        hyper = a * np.exp(u - z) + sign * c * np.exp(-u)
        trig = -np.cos(u + shift) + s * np.sin(u + shift)
    else:
        # g sinh u = sin z (e^(u - z) - e^(-u - z)) / (1 - e^(-2z)).
        hyper = math.sin(z) * (np.exp(u - z) - sign * np.exp(-u - z)) / (1.0 - ez * ez)
        trig = np.sin(u + shift)
    return np.asarray(z**n * (hyper + trig))


def gauss_points(count: int, length: float) -> tuple[Array, Array]:
    """Gauss-Legendre nodes and weights on [0, length]."""
    nodes, weights = np.polynomial.legendre.leggauss(count)
    return 0.5 * length * (nodes + 1.0), 0.5 * length * weights


@dataclass(frozen=True)
class BeamModes:
    """The first k modes of one uniform Euler-Bernoulli link (build with ``compute``).

    ``eigenvalues`` are b_k l; ``scale`` multiplies the unnormalized shapes so that
    ``shape(x)`` obeys ``normalization`` (module docstring).
    """

    boundary: Boundary
    length: float
    flexural_rigidity: float
    linear_density: float
    normalization: Normalization
    eigenvalues: Array
    scale: Array
    quadrature_points: int

    @classmethod
    def compute(cls, boundary: str, length: float, flexural_rigidity: float,
                linear_density: float, modes: int = 1, normalization: str = "tip",
                quadrature_points: int | None = None) -> BeamModes:
        """Roots, normalization and quadrature for one link (Chen 2007 section 4.2)."""
        bc = check_boundary(boundary)
        if normalization not in NORMALIZATIONS:
            raise ParameterError(f"normalization must be one of {list(NORMALIZATIONS)} "
                                 f"(got {normalization!r})")
        for name, value in (("length", length), ("flexural_rigidity", flexural_rigidity),
                            ("linear_density", linear_density)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ParameterError(f"{name} must be a finite number > 0 (got {value!r})")
        roots = eigenvalues(bc, modes)
        # Integrands up to phi''^2 oscillate like sin(2 z xi); 32 + 12 k nodes resolve
        # z <= 32 (10 modes) to rounding.
        points = 32 + 12 * modes if quadrature_points is None else int(quadrature_points)
        if points < 8:
            raise ParameterError(f"quadrature_points must be >= 8 (got {points})")
        if normalization == "tip":
            scale = np.array([1.0 / float(mode_shape(bc, z, 1.0)) for z in roots])
        else:
            x, w = gauss_points(points, float(length))
            raw = np.stack([mode_shape(bc, z, x / length) for z in roots], axis=-1)
            scale = 1.0 / np.sqrt(linear_density * np.einsum("g,gk,gk->k", w, raw, raw))
        return cls(bc, float(length), float(flexural_rigidity), float(linear_density),
                   cast(Normalization, normalization), roots, scale, points)

    @classmethod
    def from_link(cls, flexible: FlexibleLink, length: float, boundary: str,
                  normalization: str = "tip", quadrature_points: int | None = None) -> BeamModes:
        return cls.compute(boundary, length, flexible.flexural_rigidity, flexible.linear_density,
                           flexible.modes, normalization, quadrature_points)

    @property
    def count(self) -> int:
        return len(self.eigenvalues)

    def shape(self, x: ArrayLike, derivative: int = 0) -> Array:
        """d^n phi_k / dx^n at x (m), shape (..., k); n = 0..4."""
        xs = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(xs)) or np.any(xs < 0) or np.any(xs > self.length):
            raise StateError(f"x must lie in [0, length={self.length}] m")
        xi = xs / self.length
        cols = [mode_shape(self.boundary, float(z), xi, derivative) for z in self.eigenvalues]
        return np.stack(cols, axis=-1) * self.scale / self.length**derivative

    @property
    def natural_frequencies(self) -> Array:
        """omega_k = (b_k l)^2 sqrt(EI / (rho l^4)) in rad/s (Chen 2007 section 4.2 beam)."""
        return self.eigenvalues**2 * math.sqrt(
            self.flexural_rigidity / (self.linear_density * self.length**4))

    @property
    def natural_frequencies_hz(self) -> Array:
        return self.natural_frequencies / (2.0 * math.pi)

    def quadrature(self) -> tuple[Array, Array]:
        return gauss_points(self.quadrature_points, self.length)

    def stiffness(self) -> Array:
        """Modal stiffness K_f = [EI int phi_j'' phi_k'' dx] (k, k), diagonal by orthogonality.

        The strain energy is 1/2 EI int w''^2 dx (Chen 2007 eq. (1), the K_f block).
        """
        x, w = self.quadrature()
        d2 = self.shape(x, 2)
        k = self.flexural_rigidity * np.einsum("g,gj,gk->jk", w, d2, d2)
        # Off-diagonal terms are quadrature noise of exactly-orthogonal modes.
        return np.diag(np.diag(k))

    def gram(self) -> Array:
        """int rho P P^T dx for the basis P(x) = [1, x, phi_1(x), .., phi_k(x)], (k+2, k+2).

        This is the whole beam inertia the assumed-modes kinetic energy needs (Chen 2007
        eq. (1), the D blocks): the velocity of the beam point at x is linear in P(x).
        """
        x, w = self.quadrature()
        basis = np.concatenate([np.ones((len(x), 1)), x[:, None], self.shape(x)], axis=1)
        return np.asarray(self.linear_density * np.einsum("g,ga,gb->ab", w, basis, basis))
