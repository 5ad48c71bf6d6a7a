"""Demonstrations for EDRIAD: Cartesian teleoperation, scripted positive and negative
demonstrators, human teleoperation (keyboard, SpaceMouse) and recording to Minari datasets.

Collect and load (see the package README, section "Demonstrations")::

    from insertion_envs.demos import collect_demos, load_demos

    dataset = collect_demos("PegInsertRandom-v0", positive=25, negative=25, out="demos/peg")
    dataset = load_demos("demos/peg")
"""

from __future__ import annotations

import importlib
from typing import Any

# Imported on first use: recording pulls in Minari and h5py, which teleoperation alone
# (e.g. on the real arm's computer) does not need.
_EXPORTS = {
    "CartesianTeleop": "teleop",
    "MujocoKinematics": "teleop",
    "twist_to_joint_velocities": "teleop",
    "UrdfKinematics": "urdf_kinematics",
    "ScriptedInserter": "scripted",
    "TILT_BLIND_TURN_COMPLIANCE": "scripted",
    "tilt_blind_kwargs": "scripted",
    "NEGATIVE_STRATEGIES": "negatives",
    "make_negative": "negatives",
    "DemoDatasetError": "recording",
    "DemoRecorder": "recording",
    "collect_demos": "recording",
    "load_demos": "recording",
    "hole_offsets": "offset_labels",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
