"""The spring-block loader's motion over one step, in closed form.

A load point moving at velocity V pulls a block of mass M (per unit area)
through a spring of stiffness k (per unit area); the block slides on the gouge,
which resists with shear stress s.  With V and s held over a step,

    M dv/dt = k (x_load - x) - s,

so the stretch beyond equilibrium e = x_load - x - s/k obeys e'' = -(k/M) e
and the step is exact: e(t) = e0 cos(w t) + (V - v0)/w sin(w t), w = sqrt(k/M).
Increments are formed without cancellation (1 - cos = 2 sin^2), so steps as
small as 1e-15 s stay accurate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class BlockState:
    """Positions (m) of the load point and the block, the block velocity (m/s),
    and the block's mean velocity over the last step (m/s)."""

    load_position: float
    position: float
    velocity: float
    mean_velocity: float


def step(state: BlockState, dt: float, load_velocity: float, stress: float,
         mass: float, stiffness: float) -> BlockState:
    """The state after ``dt`` seconds with ``load_velocity`` and the gouge
    ``stress`` held over the step."""
    w = math.sqrt(stiffness / mass)
    e0 = state.load_position - state.position - stress / stiffness
    u0 = load_velocity - state.velocity  # de/dt at the start
    wt = w * dt
    s = math.sin(wt)
    one_minus_cos = 2.0 * math.sin(0.5 * wt) ** 2
    de = -e0 * one_minus_cos + u0 * s / w  # e(dt) - e0
    dx = load_velocity * dt - de  # block displacement over the step
    velocity = load_velocity + e0 * w * s - u0 * math.cos(wt)
    return BlockState(
        load_position=state.load_position + load_velocity * dt,
        position=state.position + dx,
        velocity=velocity,
        mean_velocity=dx / dt,
    )
