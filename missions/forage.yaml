# yaml-language-server: $schema=mission.schema.json
#
# forage: a robot collects the cans scattered over a field and brings them home.
#
# The classic MissionLab foraging FSA: WANDER until the sensor DETECTs a can, MOVE_TO it, PICK it up
# when NEAR, GO_HOME, DROP it there, and wander again. If the can is lost from sight on the way, the
# robot goes back to wandering (also when it makes no progress toward it: NoProgress); if the pick-up
# found nothing in reach, too. The run completes when
# every can has been delivered (the `end` block), or stops at the tick limit (15 minutes of sim time;
# with seeds 1 to 8 six runs bring every can home, two leave one behind).
#
#   ethogram run forage --seed 4
#   ethogram run forage --set world.objects.cans.count=3
mission: forage
description: Wander, detect, pick up and bring home every can.
ticks: 9000
seed: 1

world:
  size: [40, 40]
  dt: 0.1
  places:
    home: [5, 5]
  obstacles:
    discs:
      - {at: [20, 20], radius: 3}
      - {at: [12, 28], radius: 1.5}
      - {at: [30, 10], radius: 2}
  objects:
    cans: {class: can, count: 5, region: [[8, 8], [36, 36]], deliver_to: home, deliver_radius: 2.0}

agents:
  forager:
    class: robot
    radius: 0.4
    max_speed: 1.5
    start: [5, 5]
    heading: 45
    sensor: {range: 12}
    fsa: forage

end:
  delivered: all

triggers:
  SEE_CAN: {use: Detect, class: can}
  LOST_CAN: {use: NotDetected, class: can, debounce: 3}
  NEAR_CAN: {use: Near, class: can, distance: 0.6}
  STUCK: {use: NoProgress, seconds: 5, distance: 0.5}
  HOLDING: {use: Carrying, class: can}
  AT_HOME: {use: AtGoal, goal: home, tolerance: 1.0}
  NEXT: {use: Immediate}

assemblages:
  WANDER: {use: Wander, wander_persistence: 50}
  MOVE_TO: {use: MoveTo, class: can, avoid_obstacle_gain: 0.6}
  PICK: {use: PickUp, pickup: can, pickup_reach: 1.0}
  GO_HOME: {use: GoTo, goal: home}
  DROP: {use: Drop}

fsa:
  forage:
    start: WANDER
    states:
      WANDER:  {run: WANDER,  go: [{if: SEE_CAN, to: MOVE_TO}]}
      MOVE_TO:
        run: MOVE_TO
        go:
          - {if: NEAR_CAN, to: PICK}
          - {if: LOST_CAN or STUCK, to: WANDER}
      PICK:
        run: PICK
        go:
          - {if: HOLDING, to: GO_HOME}
          - {if: not HOLDING, to: WANDER}
      GO_HOME: {run: GO_HOME, go: [{if: AT_HOME, to: DROP}]}
      DROP:    {run: DROP,    go: [{if: NEXT, to: WANDER}]}
