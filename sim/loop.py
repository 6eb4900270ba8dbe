"""The tick loop: sense, decide, act, apply effects, step physics.

Per tick, in this order:

1. :meth:`WorldPort.begin_tick` reads every agent's position once and updates the sensors.
2. Every active agent, in file order, gets its Percept and its controller's command (m/s).
3. Effects requested this tick (detonate, pick up, end the scenario...) are applied, in agent order.
4. Observers see the tick (positions at the tick's start, the commands just given).
5. Physics steps by ``dt``.

The run stops after ``max_ticks`` ticks (``timeout``), when an effect ends the scenario
(``ended``), or when every agent is finished or inactive or an end condition holds
(``completed``).

:func:`tick_steps` is the loop as a generator, for a driver that makes some decisions from
outside (the Gymnasium environment): a controller whose ``act`` returns ``None`` is waiting for
one; the generator yields that agent's index and, resumed, calls ``act`` again with the same
Percept. :func:`run_ticks` runs it to the end, where no controller may wait.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from typing import Protocol

from ethogram.sim.percept import Percept
from ethogram.sim.port import WorldPort

__all__ = ["Controller", "Outcome", "TickObserver", "run_ticks", "tick_steps"]


class Controller(Protocol):
    """What drives one agent: a command for each Percept, and whether it has finished."""

    finished: bool

    def act(self, p: Percept) -> tuple[float, float] | None:
        """The velocity command (m/s) for this tick; ``None`` when it waits for a decision
        from outside (only under :func:`tick_steps`)."""
        ...


class TickObserver(Protocol):
    def on_tick(self, world: WorldPort) -> None:
        """Called once per tick after every agent acted and effects applied, before physics."""
        ...


@dataclass(frozen=True, slots=True)
class Outcome:
    """How a run ended: ``outcome`` is ``ended``, ``completed`` or ``timeout``; ``ticks`` the
    number of ticks run; ``reason`` a short human sentence."""

    outcome: str
    ticks: int
    reason: str


def run_ticks(
    world: WorldPort,
    controllers: Sequence[Controller],
    max_ticks: int,
    *,
    end_when: Callable[[WorldPort], str | None] | None = None,
    observer: TickObserver | None = None,
) -> Outcome:
    """Run ``world`` with one controller per agent until it ends or ``max_ticks`` have passed."""
    steps = tick_steps(world, controllers, max_ticks, end_when=end_when, observer=observer)
    try:
        waiting = next(steps)
    except StopIteration as done:
        return done.value  # type: ignore[no-any-return]
    steps.close()
    raise RuntimeError(
        f"the controller of agent {world.agents[waiting].name} waits for an outside decision; "
        "drive such a run with tick_steps"
    )


def tick_steps(
    world: WorldPort,
    controllers: Sequence[Controller],
    max_ticks: int,
    *,
    end_when: Callable[[WorldPort], str | None] | None = None,
    observer: TickObserver | None = None,
) -> Generator[int, None, Outcome]:
    """The tick loop as a generator: yields the index of an agent whose controller waits for a
    decision (see the module docstring); returns the :class:`Outcome`."""
    agents = world.agents
    pairs = list(zip(agents, controllers, strict=True))
    percept = world.percept
    command = world.command
    begin_tick, step = world.begin_tick, world.step
    result: Outcome | None = None
    while world.tick < max_ticks:
        begin_tick()
        requested = False
        for ag, ctl in pairs:
            if ag.active:
                i = ag.index
                p = percept(i)
                v = ctl.act(p)
                while v is None:  # it waits for a decision from outside
                    yield i
                    v = ctl.act(p)
                vx, vy = v
                command(i, vx, vy)
                if p.outbox:
                    requested = True
        if requested:
            world.apply_effects()
        if observer is not None:
            observer.on_tick(world)
        step()
        if world.ended is not None:
            ev = world.ended
            why = ev.details.get("reason") or "an effect ended the scenario"
            result = Outcome("ended", world.tick, f"{ev.agent}: {why}")
            break
        if end_when is not None:
            why = end_when(world)
            if why:
                result = Outcome("completed", world.tick, why)
                break
        for ag, ctl in pairs:  # is every agent finished or stopped?
            if ag.active and not ctl.finished:
                break
        else:
            result = Outcome("completed", world.tick, "every agent finished")
            break
    world.settle()
    if result is None:
        result = Outcome("timeout", world.tick, f"tick limit {max_ticks} reached")
    return result
