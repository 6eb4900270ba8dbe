# Mistake: the mission written as a list of sections.
# expect: 3:1: error: expected a mission (a mapping with mission, world, agents, fsa), found [{'mission': 'small_intercept'}, {'wo... (a list of 2)
- mission: small_intercept
- world: {size: [100, 100]}
