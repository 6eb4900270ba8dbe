"""A plugin loaded with --plugin (not installed): one trigger."""

from ethogram.sim.params import BuildContext
from ethogram.triggers import Constant, Trigger, TriggerParams, trigger


@trigger("Always", TriggerParams)
def always(pr: TriggerParams, ctx: BuildContext) -> Trigger:
    """Always true: a trigger from a plugin given with --plugin."""
    return Constant(True)
