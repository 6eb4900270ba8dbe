# Mistake: a file with nothing but a comment.
# expect: 1:1: error: expected a mission (a mapping with mission, world, agents, fsa), found null
# TODO: write the mission
