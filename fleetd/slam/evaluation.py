"""Scores of an estimated trajectory against a reference, computed by the `evo` package.

The field's standard measures (Kümmerle et al., "On measuring the accuracy of SLAM
algorithms", Autonomous Robots 2009; Sturm et al. 2012 for ATE):

- relative pose error (RPE) between poses ``delta`` scans apart, over all such pairs: the
  translation (m) and rotation (deg) of the difference of the two relative motions;
- absolute trajectory error (ATE): the RMS of the position errors after the rigid motion
  (rotation and translation, no scale) that best aligns the estimate to the reference.

Poses are planar (x, y, yaw; m, rad) with one timestamp each (s); both lists must match scan
for scan.  evo is in the ``eval`` extra (``pip install 'fleetd[eval]'``); it is imported here
only when a score is asked for.
"""
from __future__ import annotations

import copy
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class Scores:
    rpe1_m: float           # median translation error between consecutive scans
    rpe1_deg: float
    rpe10_m: float          # median between scans 10 apart
    rpe10_deg: float
    ate_rmse_m: float       # RMS position error after a rigid alignment
    ate_max_m: float

    def as_dict(self) -> dict:
        return {k: round(v, 4) for k, v in asdict(self).items()}


def _trajectory(poses: np.ndarray, stamps: np.ndarray):
    from evo.core.trajectory import PoseTrajectory3D

    p = np.asarray(poses, float)
    xyz = np.column_stack([p[:, 0], p[:, 1], np.zeros(len(p))])
    quat_wxyz = np.column_stack([np.cos(p[:, 2] / 2), np.zeros(len(p)), np.zeros(len(p)), np.sin(p[:, 2] / 2)])
    return PoseTrajectory3D(xyz, quat_wxyz, np.asarray(stamps, float))


def score(reference: list, estimate: list, stamps: list[float]) -> Scores:
    """RPE (1 and 10 scans apart, medians) and ATE of ``estimate`` against ``reference``."""
    from evo.core import metrics

    if len(reference) != len(estimate) or len(reference) != len(stamps) or len(reference) < 12:
        raise ValueError(f"need matching trajectories of at least 12 poses "
                         f"(reference {len(reference)}, estimate {len(estimate)}, stamps {len(stamps)})")
    ref, est = _trajectory(np.array(reference), stamps), _trajectory(np.array(estimate), stamps)
    median = metrics.StatisticsType.median
    rpe = {}
    for delta in (1, 10):
        for name, relation in (("m", metrics.PoseRelation.translation_part),
                               ("deg", metrics.PoseRelation.rotation_angle_deg)):
            m = metrics.RPE(relation, delta=delta, delta_unit=metrics.Unit.frames, all_pairs=True)
            m.process_data((ref, est))
            rpe[f"rpe{delta}_{name}"] = float(m.get_statistic(median))
    aligned = copy.deepcopy(est)
    aligned.align(ref, correct_scale=False)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((ref, aligned))
    return Scores(ate_rmse_m=float(ape.get_statistic(metrics.StatisticsType.rmse)),
                  ate_max_m=float(ape.get_statistic(metrics.StatisticsType.max)), **rpe)
