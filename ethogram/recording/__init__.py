"""Recording runs and learning sessions for rerun: what a recording holds and how it opens.

A recording tells the whole story of a run and opens laid out (a default blueprint, built from
a :class:`Plan`):

- ``/world/map``: the map, in world coordinates (y up: the entity flips rerun's y-down 2D
  view). Static: the world's bounds, a metre grid and its numbers, walls, obstacles (discs,
  polygons), the obstacle field's box, roads, places, a legend below the map. Per tick: each
  agent (``/world/map/agents/<name>``, moved by a transform) with its body turned by its
  heading (the world's: where a differential base points), its label (``agent: STATE``,
  placed apart from the other agents' labels), its sensor range (cut to the map when it is
  large), its command vector (what its behaviour asks, which a differential base turns
  towards) and each motor schema's weighted vector of the running assemblage (coloured by
  schema; drawn as the distance covered in ``ARROW_SECONDS`` = 3 s; an "infinite" repulsion
  at twice the top speed), the point its assemblage aims at (an intercept point, a goal); its
  trail (``/world/map/trails/<name>``: the path since the run began, a point every 5 ticks,
  redrawn every 25 ticks, fading with age); objects.
- ``/fsa/<agent>``: the agent's state as a ``StateChange`` (a state timeline); ``/replay`` the
  scenario a learning session's replay is.
- ``/triggers/<agent>/<NAME>``: each trigger's value when it was evaluated (``NAME`` / ``not
  NAME``; triggers of inactive states are not evaluated, MissionLab's demand-driven rule, and
  show no value: a lane ends, with an empty state, when the agent leaves the states using it).
- ``/graph/<fsa>``: each FSA an agent runs, drawn from its layout
  (:mod:`ethogram.missions.layout`: graphviz's, or ours): states, the start, transitions with
  their guards; ``/graph/<fsa>/at/<agent>`` frames the state each agent is in.
- ``/log``: transitions, effects and, when learning, decisions as a text log.
- ``/learn/...`` (learning): per scenario reward (and its running mean), rewarded, ticks,
  policy changes, alpha, epsilon and every Q value, on the ``scenario`` timeline: the paper's
  Figs. 2 and 3; ``/learn/q_table`` the Q-table after each scenario (its Table 1).
- ``/study/...`` (an experiment, :func:`record_study`): its two charts against the grid's value.

Timelines: ``tick`` and ``sim_time`` (the tick in simulated seconds); ``scenario`` when
learning. A learning recording replays chosen scenarios in full (``first``, ``last``,
``every:N``, ``all``) one after another, on continuous ``tick`` and ``sim_time`` timelines.

Cost: per-tick data is captured in plain lists and handed over every ``flush_every`` ticks and at
the end; static geometry is logged once; what is derived (colours, headings, the sensor arcs,
trail pieces, where an agent is in a graph) is built from the captured rows where the stream
lives. The recorders describe what to log as plain data to a
:class:`~ethogram.streams.Sink`; by default a writer process builds the columns from the
captured rows, hands them to rerun and writes the file on another core (:mod:`ethogram.streams`,
the module that talks to rerun). With
recording off no recorder exists and the tick does no recording work. A run interrupted by Ctrl-C
flushes what it has, so the file stays readable.
"""

from ethogram.recording.capture import RunRecorder
from ethogram.recording.layout import Plan, blueprint, plan_for
from ethogram.recording.learning import LearningRecorder, ScenarioSelection
from ethogram.recording.record import open_stream, record_run, record_session
from ethogram.recording.study import record_study

__all__ = [
    "LearningRecorder",
    "Plan",
    "RunRecorder",
    "ScenarioSelection",
    "blueprint",
    "open_stream",
    "plan_for",
    "record_run",
    "record_session",
    "record_study",
]
