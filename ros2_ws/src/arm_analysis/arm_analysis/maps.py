"""Configuration maps over (q2, q3): the vibration controllability of Chen 2007 Figs. 2 and 3,
and the sign of the STLC second-order form (where the paper's Theorem 1 holds).

Everything is vectorized over the grid (one batched evaluation, no Python loop over points).
Angles in the files and figures are degrees; q1 (and any joint beyond 3) is held at 0 -- the
inertia does not depend on q1.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from arm_model import ArmModel
from arm_model.flexible import FlexibleArmModel
from numpy.typing import NDArray

from . import lie
from .errors import QueryError
from .linear import DEFAULT_RTOL, controllability_matrix
from .stlc import g_sets
from .vibration import (
    gamma_singular_values,
    modal_reachability,
    reduced_inverse_blocks,
    vibration_state_space,
)

Array = NDArray[np.floating[Any]]


def degree_grid(step: float = 1.0) -> Array:
    """0, step, ..., 360 degrees (361 points for step 1: both ends, as a closed surface)."""
    if not isinstance(step, int | float) or not 0.01 <= step <= 90.0:
        raise QueryError(f"grid step must be in [0.01, 90] degrees (got {step!r})")
    count = round(360.0 / step) + 1
    return np.linspace(0.0, 360.0, count)


def _grid_configurations(n: int, q2_deg: Array, q3_deg: Array) -> Array:
    if n < 3:
        raise QueryError(f"maps vary q2 and q3: the model needs at least 3 joints (has {n})")
    q = np.zeros((q2_deg.size, q3_deg.size, n))
    q[..., 1] = np.deg2rad(q2_deg)[:, None]
    q[..., 2] = np.deg2rad(q3_deg)[None, :]
    return q


@dataclass(frozen=True)
class ConfigurationMap:
    """A scalar over the (q2, q3) grid (degrees), with its minima and singular points."""

    title: str
    quantity: str
    passive_joints: tuple[int, ...]
    q2_deg: Array
    q3_deg: Array
    values: Array                      # (len(q2), len(q3))
    singular: NDArray[np.bool_]        # where the tested property fails

    def global_minimum(self) -> tuple[float, float, float]:
        i, j = np.unravel_index(int(np.argmin(self.values)), self.values.shape)
        return float(self.q2_deg[i]), float(self.q3_deg[j]), float(self.values[i, j])

    def global_maximum(self) -> tuple[float, float, float]:
        i, j = np.unravel_index(int(np.argmax(self.values)), self.values.shape)
        return float(self.q2_deg[i]), float(self.q3_deg[j]), float(self.values[i, j])

    def local_minima(self, limit: int = 12) -> list[tuple[float, float, float]]:
        """Strict-or-equal minima over the 8 neighbours (periodic grid), smallest first."""
        core = self.values[:-1, :-1] if self._closed() else self.values
        neighbours = [np.roll(np.roll(core, di, 0), dj, 1)
                      for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]
        is_min = np.all([core <= nb for nb in neighbours], axis=0)
        is_min &= np.any([core < nb for nb in neighbours], axis=0)
        idx = np.argwhere(is_min)
        order = np.argsort(core[is_min])[:limit]
        return [(float(self.q2_deg[i]), float(self.q3_deg[j]), float(core[i, j]))
                for i, j in idx[order]]

    def q3_of_row_minima(self) -> Array:
        """For each q2, the q3 (degrees) where the value is smallest."""
        return np.asarray(self.q3_deg[np.argmin(self.values, axis=1)])

    def singular_configurations(self, limit: int = 50) -> list[tuple[float, float]]:
        idx = np.argwhere(self.singular)
        return [(float(self.q2_deg[i]), float(self.q3_deg[j])) for i, j in idx[:limit]]

    def _closed(self) -> bool:
        return bool(self.q2_deg[-1] - self.q2_deg[0] == 360.0
                    and self.q3_deg[-1] - self.q3_deg[0] == 360.0)

    def summary(self) -> dict[str, Any]:
        return {"title": self.title, "quantity": self.quantity,
                "passive_joints": list(self.passive_joints),
                "grid": [int(self.q2_deg.size), int(self.q3_deg.size)],
                "global_minimum_q2_q3_value": list(self.global_minimum()),
                "global_maximum_q2_q3_value": list(self.global_maximum()),
                "local_minima_q2_q3_value": [list(m) for m in self.local_minima()],
                "singular_count": int(self.singular.sum()),
                "singular_configurations_q2_q3": [list(c) for c in
                                                  self.singular_configurations()]}

    def save_csv(self, path: Path) -> Path:
        with path.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["q2_deg", "q3_deg", self.quantity, "singular"])
            q2, q3 = np.meshgrid(self.q2_deg, self.q3_deg, indexing="ij")
            for a, b, v, s in zip(q2.ravel(), q3.ravel(), self.values.ravel(),
                                  self.singular.ravel(), strict=True):
                writer.writerow([f"{a:g}", f"{b:g}", f"{v:.10g}", int(s)])
        return path

    def save_npz(self, path: Path) -> Path:
        np.savez_compressed(path, q2_deg=self.q2_deg, q3_deg=self.q3_deg, values=self.values,
                            singular=self.singular, quantity=self.quantity,
                            passive_joints=np.array(self.passive_joints))
        return path

    def save_png(self, path: Path, zlabel: str | None = None) -> Path:
        """A surface like Chen 2007 Figs. 2/3, beside a top view with the minima marked."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(11, 4.6))
        surface = fig.add_subplot(1, 2, 1, projection="3d")
        q2, q3 = np.meshgrid(self.q2_deg, self.q3_deg, indexing="ij")
        stride = max(1, self.q2_deg.size // 72)
        surface.plot_surface(q2, q3, self.values, rstride=stride, cstride=stride,
                             cmap="viridis", linewidth=0, antialiased=True)
        surface.set_xlabel("q2 (deg)")
        surface.set_ylabel("q3 (deg)")
        surface.set_zlabel(zlabel or self.quantity)
        top = fig.add_subplot(1, 2, 2)
        image = top.pcolormesh(q3, q2, self.values, shading="auto", cmap="viridis")
        fig.colorbar(image, ax=top, label=zlabel or self.quantity)
        q2m, q3m, _ = self.global_minimum()
        top.plot([q3m], [q2m], "rx", markersize=10, label="global minimum")
        if self.singular.any():
            idx = np.argwhere(self.singular)
            top.plot(self.q3_deg[idx[:, 1]], self.q2_deg[idx[:, 0]], "o", markersize=5,
                     markerfacecolor="none", markeredgecolor="red", label="singular")
        top.set_xlabel("q3 (deg)")
        top.set_ylabel("q2 (deg)")
        top.legend(loc="upper right", fontsize=8)
        fig.suptitle(self.title)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path


def vibration_map(model: FlexibleArmModel, q2_deg: Array, q3_deg: Array,
                  rtol: float = DEFAULT_RTOL) -> tuple[ConfigurationMap, ConfigurationMap]:
    """Minimum singular value of Gamma (Chen 2007 eq. (14), Figs. 2-3) and the smallest modal
    reachability alpha_i (eq. (22)) over the grid; singular where the smallest singular value
    is at most rtol times the largest singular value on the map (rank Gamma < 2l)."""
    q = _grid_configurations(model.n, np.asarray(q2_deg, float), np.asarray(q3_deg, float))
    minv_ff, minv_fa = reduced_inverse_blocks(model, q)
    stiffness = model.stiffness
    a, b = vibration_state_space(minv_ff, minv_fa, stiffness)
    sv = gamma_singular_values(controllability_matrix(a, b))
    smallest = sv[..., -1]
    # Absolute threshold from the whole map: with one mode both singular values vanish
    # together, so a per-configuration ratio cannot see the rank drop.
    threshold = rtol * float(sv[..., 0].max())
    singular = smallest <= threshold
    _, alpha = modal_reachability(minv_ff, minv_fa, stiffness)
    passive = model.passive_joints
    label = f"passive joint {', '.join(map(str, passive))}"
    return (ConfigurationMap(f"Minimum singular value of Gamma ({label})",
                             "min_singular_value", passive, q2_deg, q3_deg, smallest, singular),
            ConfigurationMap(f"Smallest modal reachability alpha ({label})",
                             "min_modal_reachability", passive, q2_deg, q3_deg,
                             alpha.min(axis=-1), alpha.min(axis=-1) <= threshold))


def second_order_form_map(model: ArmModel, q2_deg: Array, q3_deg: Array,
                          rtol: float = 1e-9) -> ConfigurationMap:
    """lambda_min * lambda_max / max|lambda|^2 of the form beta_ij = [g_i,[f,g_j]] (passive
    velocity component) at the rest configurations of the grid: < 0 where the form is
    indefinite (STLC by the second-order test), >= 0 (marked singular) where it is semidefinite
    or zero -- the configurations where Theorem 1's argument fails.

    One passive joint and no gravity (then the brackets are multiples of e_p at rest).
    """
    if len(model.passive_joints) != 1 or model.params.gravity != 0.0:
        raise QueryError("second_order_form_map needs one passive joint and gravity off")
    q = _grid_configurations(model.n, np.asarray(q2_deg, float), np.asarray(q3_deg, float))
    x = np.concatenate([q, np.zeros_like(q)], axis=-1)
    m = len(model.active_joints)
    brackets = g_sets(m, 2)[2]
    values = lie.bracket_values(model, x, brackets)
    p = int(model.passive_index[0])
    beta = values[..., model.n + p].reshape(*q.shape[:-1], m, m)
    eig = np.linalg.eigvalsh(0.5 * (beta + np.swapaxes(beta, -1, -2)))
    scale = np.max(np.abs(eig), axis=-1)
    safe = np.where(scale > 0, scale, 1.0)
    indicator = np.where(scale > 0, eig[..., 0] * eig[..., -1] / safe**2, 0.0)
    singular = indicator >= -rtol
    label = f"passive joint {p + 1}"
    return ConfigurationMap(f"STLC second-order form: l_min l_max / max|l|^2 ({label})",
                            "form_indicator", model.passive_joints, q2_deg, q3_deg, indicator,
                            singular)
