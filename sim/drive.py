"""Drives: how an agent's base turns a world-frame velocity command into motion.

Assemblages answer with a world-frame vector ``(vx, vy)``: a holonomic base (``drive:
holonomic``, the default) moves along it at once. A differential base (``drive:
differential``: two driven wheels, a unicycle) can only move along its heading and must turn
to move elsewhere. :class:`DifferentialDrive` turns the same vector into a forward speed ``v``
(m/s) and a turn rate ``omega`` (rad/s) the standard way:

- heading error ``e``: the angle from the base's heading to the command's direction, wrapped
  to ``(-pi, pi]``;
- ``omega = clip(e / dt, -turn_rate, turn_rate)``: turn towards it as fast as the base can,
  without overshooting within the tick;
- ``v = |command| * cos(e')`` where ``e'`` is the error left after this tick's turn, and 0 when
  ``cos(e') <= 0`` (the base never backs up: it turns on the spot first);
- ``v`` changes by at most ``acceleration * dt`` per tick and never exceeds ``top_speed``.

A zero command brakes (``v`` towards 0 at ``acceleration``) without turning. The world either
integrates the pose itself (:meth:`DifferentialDrive.steer`, the pymunk world: it drives the
body along the new heading) or hands ``(v, omega)`` to a simulator or a robot that does
(:meth:`DifferentialDrive.control`; ``cmd_vel`` on ROS 2). Plain floats, no allocation.
"""

from __future__ import annotations

import math

__all__ = ["DRIVES", "DifferentialDrive", "wrap_angle"]

#: The drives an agent may have (``agents.<name>.drive``).
DRIVES = ("holonomic", "differential")

_PI = math.pi
_TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """``a`` (rad) wrapped to ``(-pi, pi]``."""
    a = math.fmod(a + _PI, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - _PI


class DifferentialDrive:
    """A differential base's controller and, for worlds that need it, its heading.

    - ``top_speed`` (m/s): the fastest it drives forward (the agent's ``max_speed``);
    - ``turn_rate`` (rad/s): the fastest it turns on the spot or while driving;
    - ``acceleration`` (m/s^2): the largest change of forward speed per second (braking too);
    - ``heading`` (rad): where it points now (kept here by :meth:`steer`);
    - ``v`` (m/s): the forward speed it drives at now;
    - ``ask_x``, ``ask_y`` (m/s): the world-frame command it was last given (by
      :meth:`control`): what the behaviour asked for, which a recording draws as the agent's
      command while the body turns towards it.
    """

    __slots__ = ("acceleration", "ask_x", "ask_y", "heading", "top_speed", "turn_rate", "v")

    def __init__(
        self, top_speed: float, turn_rate: float, acceleration: float, heading: float = 0.0
    ) -> None:
        self.top_speed = top_speed
        self.turn_rate = turn_rate
        self.acceleration = acceleration
        self.heading = heading
        self.v = 0.0
        self.ask_x = self.ask_y = 0.0

    def reset(self, heading: float) -> None:
        """Standing still, pointing at ``heading`` (rad)."""
        self.heading = heading
        self.v = 0.0
        self.ask_x = self.ask_y = 0.0

    def control(self, vx: float, vy: float, heading: float, dt: float) -> tuple[float, float]:
        """``(v, omega)`` (m/s, rad/s) that follow the world-frame command ``(vx, vy)`` (m/s)
        from ``heading`` (rad) over one tick of ``dt`` s (see the module docstring)."""
        self.ask_x = vx
        self.ask_y = vy
        speed = math.hypot(vx, vy)
        if speed > 1e-9:
            err = wrap_angle(math.atan2(vy, vx) - heading)
            limit = self.turn_rate
            omega = err / dt
            if omega > limit:
                omega = limit
            elif omega < -limit:
                omega = -limit
            c = math.cos(err - omega * dt)
            target = speed * c if c > 0.0 else 0.0
        else:
            omega = 0.0
            target = 0.0
        if target > self.top_speed:
            target = self.top_speed
        v = self.v
        dv = self.acceleration * dt
        if target > v + dv:
            v += dv
        elif target < v - dv:
            v -= dv
        else:
            v = target
        self.v = v
        return v, omega

    def steer(self, vx: float, vy: float, dt: float) -> tuple[float, float]:
        """Turn and drive for one tick from the command ``(vx, vy)`` (m/s): the new heading is
        kept in ``heading``; returns the world-frame velocity (m/s) along it."""
        v, omega = self.control(vx, vy, self.heading, dt)
        h = self.heading
        if omega != 0.0:
            h = wrap_angle(h + omega * dt)
            self.heading = h
        return v * math.cos(h), v * math.sin(h)
