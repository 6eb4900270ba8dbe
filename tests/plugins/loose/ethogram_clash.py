"""A plugin module whose trigger takes a built-in's name: loading it must fail, naming both."""

from ethogram.sim.params import BuildContext
from ethogram.triggers import Constant, Trigger, TriggerParams, trigger


@trigger("Near", TriggerParams)
def near(pr: TriggerParams, ctx: BuildContext) -> Trigger:
    """Always true (and a clash with the built-in Near)."""
    return Constant(True)
