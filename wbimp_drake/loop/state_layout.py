"""Where each part of the closed loop's state sits in the Diagram's state vector."""

from __future__ import annotations

import dataclasses
import typing

import numpy as np

from pydrake.systems.framework import Context, Diagram, System

from wbimp_drake.robot.config import RobotModel


class BuiltLoop(typing.Protocol):
    """What the state layout and the rest state read of a ClosedLoop, which builds on them."""

    @property
    def diagram(self) -> Diagram: ...

    @property
    def plant(self) -> typing.Optional[System]: ...

    @property
    def admittance(self) -> System: ...

    @property
    def robot(self) -> RobotModel: ...


@dataclasses.dataclass(frozen=True)
class StateLayout:
    """Where the plant's (q, v) and the admittance's (r_des, rd_des) sit in the
    Diagram's continuous state vector."""

    size: int
    q: np.ndarray
    v: np.ndarray
    r_des: np.ndarray
    rd_des: np.ndarray
    num_base: int

    @staticmethod
    def of(loop: BuiltLoop, context: Context) -> StateLayout:
        """Finds the slots by marking each state entry in a probe copy of ``context``."""
        probe = context.Clone()
        total = probe.get_continuous_state_vector().size()
        probe.SetContinuousState(np.zeros(total))
        plant_context = loop.plant.GetMyMutableContextFromRoot(probe)
        n_plant = loop.robot.num_states
        loop.plant.SetPositionsAndVelocities(plant_context, np.arange(1.0, n_plant + 1))
        admittance_context = loop.admittance.GetMyMutableContextFromRoot(probe)
        n_adm = 2 * loop.robot.num_base
        admittance_context.SetContinuousState(np.arange(1.0, n_adm + 1) + n_plant)
        marked = probe.get_continuous_state_vector().CopyToVector()
        where = {int(value): i for i, value in enumerate(marked) if value}
        plant_slots = np.array([where[k] for k in range(1, n_plant + 1)])
        adm_slots = np.array([where[n_plant + k] for k in range(1, n_adm + 1)])
        npos, nr = loop.robot.num_positions, loop.robot.num_base
        return StateLayout(
            size=total,
            q=plant_slots[:npos],
            v=plant_slots[npos:],
            r_des=adm_slots[:nr],
            rd_des=adm_slots[nr:],
            num_base=nr,
        )
