"""A 2D pose graph optimised by sparse nonlinear least squares (S4's back end).

Nodes are poses (x, y, yaw; world frame, m and rad).  An edge (i, j, z, Ω) says node j seen
from node i is z (`fleetd.slam.se2.between`), with information Ω (the inverse of z's 3 x 3
covariance).  Its error is e = z⁻¹ ⊕ (x_i⁻¹ ⊕ x_j); `optimise` minimises Σ eᵀΩe by
Levenberg–Marquardt: the Jacobians in closed form, the normal equations assembled as a sparse
matrix and solved by scipy's sparse LU (SuperLU).  The first node is held fixed (the gauge).

Edges flagged ``robust`` (loop closures) are weighted by the Cauchy kernel, w = 1 / (1 + χ²/c²),
so one wrong closure pulls with bounded force while the others win; `chi2` gives each edge's
χ² = eᵀΩe so a caller can refuse closures that do not fit (a 3-dof χ² test).

A prior (node, z, Ω) says node's pose is z in the world (a GNSS position: Ω zero on yaw); its
error is x − z.  A graph with priors has no gauge node: the priors place it in the world.
Why not g2o or GTSAM: a 2D graph of a few thousand nodes solves in milliseconds with scipy,
which the station already has, and the solver stays readable in one page.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fleetd.slam.se2 import Pose2


class PoseGraph:
    def __init__(self, cauchy_c: float = 3.0):
        self.poses = np.zeros((0, 3))
        self._i: list[int] = []
        self._j: list[int] = []
        self._z: list[np.ndarray] = []
        self._info: list[np.ndarray] = []
        self._robust: list[bool] = []
        self._alive: list[bool] = []
        self._prior_node: list[int] = []
        self._prior_z: list[np.ndarray] = []
        self._prior_info: list[np.ndarray] = []
        self._prior_cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None   # the lists as arrays
        self.cauchy_c = cauchy_c

    # -- building -------------------------------------------------------------------------
    def add_node(self, pose: Pose2) -> int:
        self.poses = np.vstack([self.poses, np.asarray(pose, float)[None, :]])
        return len(self.poses) - 1

    def add_edge(self, i: int, j: int, z: Pose2, information: np.ndarray, robust: bool = False) -> int:
        """Add the constraint "node j seen from node i is z"; returns the edge's id."""
        if not (0 <= i < len(self.poses) and 0 <= j < len(self.poses)) or i == j:
            raise ValueError(f"edge ({i}, {j}) needs two distinct existing nodes (have {len(self.poses)})")
        info = np.asarray(information, float).reshape(3, 3)
        self._i.append(i)
        self._j.append(j)
        self._z.append(np.asarray(z, float))
        self._info.append(0.5 * (info + info.T))
        self._robust.append(robust)
        self._alive.append(True)
        return len(self._i) - 1

    def add_prior(self, node: int, z: Pose2, information: np.ndarray) -> None:
        """Add the robust constraint "node's pose is z (world frame)", information 3 x 3 (a zero
        row and column leave that part free, e.g. the yaw of a GNSS position)."""
        if not 0 <= node < len(self.poses):
            raise ValueError(f"prior on node {node}, which does not exist (have {len(self.poses)})")
        info = np.asarray(information, float).reshape(3, 3)
        self._prior_node.append(node)
        self._prior_z.append(np.asarray(z, float))
        self._prior_info.append(0.5 * (info + info.T))
        self._prior_cache = None

    @property
    def prior_count(self) -> int:
        return len(self._prior_node)

    def remove_edge(self, edge: int) -> None:
        self._alive[edge] = False

    def edge_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The live edges' (i, j, z (m x 3), robust)."""
        _, i, j, z, _, robust = self._arrays()
        return i, j, z, robust

    @property
    def edge_count(self) -> int:
        return sum(self._alive)

    # -- errors ---------------------------------------------------------------------------
    def _arrays(self, ids: np.ndarray | None = None):
        ids = np.flatnonzero(self._alive) if ids is None else np.asarray(ids, int)
        i = np.asarray(self._i, int)[ids]
        j = np.asarray(self._j, int)[ids]
        z = np.asarray(self._z, float).reshape(-1, 3)[ids]
        info = np.asarray(self._info, float).reshape(-1, 3, 3)[ids]
        robust = np.asarray(self._robust, bool)[ids]
        return ids, i, j, z, info, robust

    @staticmethod
    def _errors(poses: np.ndarray, i, j, z):
        """Errors (m x 3) and the Jacobians' parts for edges (i, j, z) at ``poses``."""
        xi, xj = poses[i], poses[j]
        ci, si = np.cos(xi[:, 2]), np.sin(xi[:, 2])
        cz, sz = np.cos(z[:, 2]), np.sin(z[:, 2])
        dt = xj[:, :2] - xi[:, :2]
        # d = R_iᵀ (t_j − t_i): node j's position seen from node i
        d = np.column_stack([ci * dt[:, 0] + si * dt[:, 1], -si * dt[:, 0] + ci * dt[:, 1]])
        r = d - z[:, :2]
        e = np.column_stack([cz * r[:, 0] + sz * r[:, 1], -sz * r[:, 0] + cz * r[:, 1],
                             (xj[:, 2] - xi[:, 2] - z[:, 2] + math.pi) % (2 * math.pi) - math.pi])
        return e, (ci, si, cz, sz, dt)

    def chi2(self, edges: list[int] | None = None) -> np.ndarray:
        """eᵀΩe of the given edges (all live ones when None), at the current poses."""
        ids, i, j, z, info, _ = self._arrays(None if edges is None else np.asarray(edges, int))
        if len(ids) == 0:
            return np.zeros(0)
        e, _ = self._errors(self.poses, i, j, z)
        return np.einsum("mi,mij,mj->m", e, info, e)

    def cost(self) -> float:
        return float(self._robust_cost(self.poses, *self._arrays()[1:]))

    def _robust_cost(self, poses, i, j, z, info, robust) -> float:
        cc = self.cauchy_c ** 2
        total = 0.0
        if len(i):
            e, _ = self._errors(poses, i, j, z)
            c2 = np.einsum("mi,mij,mj->m", e, info, e)
            total += float(np.where(robust, cc * np.log1p(c2 / cc), c2).sum())
        if self._prior_node:
            total += float((cc * np.log1p(self._prior_chi2(poses) / cc)).sum())
        return total

    def _prior_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The priors' (nodes, z (m x 3), information (m x 3 x 3)), built once per change, not per cost."""
        if self._prior_cache is None:
            self._prior_cache = (np.asarray(self._prior_node, int), np.asarray(self._prior_z, float).reshape(-1, 3),
                                 np.asarray(self._prior_info, float).reshape(-1, 3, 3))
        return self._prior_cache

    def _prior_errors(self, poses: np.ndarray) -> np.ndarray:
        node, z, _ = self._prior_arrays()
        e = poses[node] - z          # a new array: the cached z is never written
        e[:, 2] = (e[:, 2] + math.pi) % (2 * math.pi) - math.pi
        return e

    def _prior_chi2(self, poses: np.ndarray) -> np.ndarray:
        e = self._prior_errors(poses)
        return np.einsum("mi,mij,mj->m", e, self._prior_arrays()[2], e)

    # -- optimisation ---------------------------------------------------------------------
    def optimise(self, iterations: int = 20, tolerance: float = 1e-6) -> float:
        """Levenberg–Marquardt from the current poses; returns the final (robust) cost."""
        _, i, j, z, info, robust = self._arrays()
        n = len(self.poses)
        free = 0 if self._prior_node else 1          # without priors, node 0 is the gauge
        if n - free < 1 or (len(i) == 0 and not self._prior_node):
            return 0.0
        lam = 1e-4
        cost = self._robust_cost(self.poses, i, j, z, info, robust)
        for _ in range(iterations):
            H, b = self._normal_equations(self.poses, i, j, z, info, robust)
            H = H.tocsc()
            diag = H.diagonal()
            step_found = False
            for _ in range(10):
                A = H + sp.diags(lam * (diag + 1e-9), format="csc")
                dx = spla.spsolve(A[3 * free:, 3 * free:], -b[3 * free:])
                trial = self.poses.copy()
                trial[free:] += dx.reshape(-1, 3)
                trial[:, 2] = (trial[:, 2] + math.pi) % (2 * math.pi) - math.pi
                new_cost = self._robust_cost(trial, i, j, z, info, robust)
                if new_cost <= cost:
                    step_found = True
                    break
                lam *= 10.0
            if not step_found:
                break
            improvement = cost - new_cost
            self.poses, cost = trial, new_cost
            lam = max(lam / 10.0, 1e-9)
            if improvement <= tolerance * max(cost, 1e-12):
                break
        return cost

    def _normal_equations(self, poses, i, j, z, info, robust):
        e, (ci, si, cz, sz, dt) = self._errors(poses, i, j, z)
        m = len(i)
        # Rz = [[cz, -sz], [sz, cz]];  e_t = Rzᵀ (R_iᵀ (t_j − t_i) − t_z)
        RzT = np.stack([np.stack([cz, sz], -1), np.stack([-sz, cz], -1)], 1)          # m x 2 x 2
        RiT = np.stack([np.stack([ci, si], -1), np.stack([-si, ci], -1)], 1)
        dRiT = np.stack([np.stack([-si, ci], -1), np.stack([-ci, -si], -1)], 1)        # ∂R_iᵀ/∂θ_i
        A = np.zeros((m, 3, 3))          # ∂e/∂x_i
        B = np.zeros((m, 3, 3))          # ∂e/∂x_j
        RR = RzT @ RiT
        A[:, :2, :2] = -RR
        A[:, :2, 2] = np.einsum("mab,mbc,mc->ma", RzT, dRiT, dt)
        A[:, 2, 2] = -1.0
        B[:, :2, :2] = RR
        B[:, 2, 2] = 1.0
        if robust.any():
            c2 = np.einsum("mi,mij,mj->m", e, info, e)
            w = np.where(robust, 1.0 / (1.0 + c2 / self.cauchy_c ** 2), 1.0)
            info = info * w[:, None, None]
        At_O = np.einsum("mki,mkl->mil", A, info)
        Bt_O = np.einsum("mki,mkl->mil", B, info)
        Hii, Hij = At_O @ A, At_O @ B
        Hjj = Bt_O @ B
        bi = np.einsum("mil,ml->mi", At_O, e)
        bj = np.einsum("mil,ml->mi", Bt_O, e)
        n3 = 3 * len(poses)
        r3, c3 = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
        rows = np.concatenate([(3 * i)[:, None, None] + r3, (3 * i)[:, None, None] + r3,
                               (3 * j)[:, None, None] + r3, (3 * j)[:, None, None] + r3]).ravel()
        cols = np.concatenate([(3 * i)[:, None, None] + c3, (3 * j)[:, None, None] + c3,
                               (3 * i)[:, None, None] + c3, (3 * j)[:, None, None] + c3]).ravel()
        vals = np.concatenate([Hii, Hij, np.transpose(Hij, (0, 2, 1)), Hjj]).ravel()
        H = sp.coo_matrix((vals, (rows, cols)), shape=(n3, n3))
        b = np.zeros(n3)
        np.add.at(b, (3 * i)[:, None] + np.arange(3), bi)
        np.add.at(b, (3 * j)[:, None] + np.arange(3), bj)
        if self._prior_node:                       # ∂e/∂x = I; Cauchy-weighted like the closures
            node, _, pinfo = self._prior_arrays()
            pe = self._prior_errors(poses)
            c2 = np.einsum("mi,mij,mj->m", pe, pinfo, pe)
            pinfo = pinfo * (1.0 / (1.0 + c2 / self.cauchy_c ** 2))[:, None, None]
            pr = ((3 * node)[:, None, None] + r3).ravel()
            pc = ((3 * node)[:, None, None] + c3).ravel()
            H = H + sp.coo_matrix((pinfo.ravel(), (pr, pc)), shape=(n3, n3))
            np.add.at(b, (3 * node)[:, None] + np.arange(3), np.einsum("mij,mj->mi", pinfo, pe))
        return H, b
