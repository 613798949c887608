# Paraphrases of the paper's six utterances (Appendix "Natural Language Utterances", ordered
# by specificity), for `qlap compare --utterances paraphrases` (docs/experiments.md).
#
# Written fresh, per level and per kind of feature, so they work on any domain: each is about
# the feature the scenario's corrections are about (the one whose weight moves most from
# weights.initial to weights.ground_truth). `hazard` phrases are for a feature marked
# `hazard: true` (something to keep away from), `other` for the rest. Placeholders are filled
# from that feature's entry under `features:` below (or, for a feature not listed there, from
# its scenario metadata: {object} is its first `words` entry, {concept} its last, {category}
# "obstacle" for a hazard and {object} otherwise):
#   {category}  a generic class of thing    ("Avoid the obstacle.")
#   {concept}   a related idea or area      ("Stay away from construction zones.")
#   {object}    the exact thing             ("Steer clear of the cone.")
# Levels 1-3 name nothing, as the paper's first three utterances do.

levels:
  - level: 1
    name: most ambiguous
    paper: "Be careful."
    hazard:
      - "Careful now."
      - "Take care."
      - "Easy there."
      - "Be cautious."
      - "Watch it."
      - "Go carefully."
      - "Heads up."
      - "Careful!"
      - "Please be careful here."
      - "Steady, steady."
    other:
      - "Not quite like that."
      - "That's not quite right."
      - "Hmm, not like that."
      - "Try that differently."
      - "Almost, but not quite."
      - "That could be better."
      - "Not the way I'd do it."
      - "Something's off."
      - "Do that a bit better."
      - "Rethink that."
  - level: 2
    name: moderate ambiguity
    paper: "Watch out for that thing."
    hazard:
      - "Look out for that."
      - "Watch that thing."
      - "Mind that thing there."
      - "Careful of that thing."
      - "Keep an eye on that."
      - "Watch out for that one."
      - "Look out, there's something there."
      - "Be wary of that thing."
      - "Watch that over there."
      - "Heads up about that thing."
    other:
      - "Watch that."
      - "Mind that thing."
      - "Pay attention to that."
      - "Keep an eye on that one."
      - "Notice that?"
      - "Look at that."
      - "Think about that thing."
      - "Don't ignore that."
      - "That one matters."
      - "Watch that part."
  - level: 3
    name: moderate specificity
    paper: "Stay away from that thing."
    hazard:
      - "Keep away from that thing."
      - "Stay clear of that."
      - "Give that thing some room."
      - "Keep your distance from that."
      - "Don't get close to that thing."
      - "Back off from that thing."
      - "Keep well away from that."
      - "Leave more space around that thing."
      - "Don't go near that."
      - "Move away from that thing."
    other:
      - "Change that thing."
      - "Fix that."
      - "Adjust that thing."
      - "Do something about that."
      - "Sort that out."
      - "Correct that one."
      - "Handle that better."
      - "Get that right."
      - "Deal with that thing."
      - "Work on that."
  - level: 4
    name: specific action
    paper: "Avoid the obstacle."
    hazard:
      - "Try to avoid the {category}."
      - "Go around the {category}."
      - "Keep clear of the {category}."
      - "Don't hit the {category}."
      - "Stay off the {category}."
      - "Dodge the {category}."
      - "Give the {category} a wide berth."
      - "Steer around the {category}."
      - "Keep away from the {category}."
      - "Don't run into the {category}."
    other:
      - "Mind the {category}."
      - "Pay more attention to the {category}."
      - "Watch your {category}."
      - "Take the {category} into account."
      - "Care more about the {category}."
      - "Keep the {category} in mind."
      - "Think about your {category}."
      - "Focus on the {category}."
      - "Don't neglect the {category}."
      - "Prioritise the {category}."
  - level: 5
    name: specific action, a related idea
    paper: "Stay away from construction zones."
    hazard:
      - "Stay out of {concept}."
      - "Keep away from {concept}."
      - "Avoid {concept}."
      - "Don't go into {concept}."
      - "Keep your distance from {concept}."
      - "Steer clear of {concept}."
      - "Give {concept} plenty of room."
      - "Stay well clear of {concept}."
      - "Stay far from {concept}."
      - "Don't get near {concept}."
    other:
      - "Respect {concept}."
      - "Think about {concept}."
      - "Keep {concept} in mind."
      - "Pay attention to {concept}."
      - "Mind {concept}."
      - "Take {concept} seriously."
      - "Be more aware of {concept}."
      - "Don't forget about {concept}."
      - "Care about {concept}."
      - "Watch {concept}."
  - level: 6
    name: most specific
    paper: "Steer clear of the cone."
    hazard:
      - "Stay away from the {object}."
      - "Keep your distance from the {object}."
      - "Avoid the {object}."
      - "Don't get close to the {object}."
      - "Give the {object} more room."
      - "Keep well away from the {object}."
      - "Go wide around the {object}."
      - "Don't touch the {object}."
      - "Move away from the {object}."
      - "Stay clear of that {object}."
    other:
      - "Watch your {object}."
      - "Mind the {object}."
      - "Pay attention to the {object}."
      - "Get the {object} right."
      - "Watch the {object} closely."
      - "Do better on the {object}."
      - "Give the {object} more priority."
      - "Care more about the {object}."
      - "The {object} matters most."
      - "Think about the {object}."

# What the placeholders become for the features qlap's scenarios have.
features:
  # driving
  cone_distance: {object: cone, concept: construction zones, category: obstacle}
  puddle_distance: {object: puddle, concept: wet patches, category: obstacle}
  car_distance: {object: car, concept: traffic, category: obstacle}
  speed_desirability: {object: speed, concept: the speed limit, category: pace}
  lane_alignment: {object: lane, concept: the lane lines, category: position}
  off_road: {object: road edge, concept: the shoulder, category: edge}
  # robosuite two_block
  green_clearance: {object: green block, concept: green things, category: obstacle}
  zone_c_clearance: {object: blue zone, concept: restricted areas, category: obstacle}
  velocity: {object: speed, concept: fast motions, category: pace}
  collision_safety: {object: table, concept: collisions, category: surface}
  joint_safety: {object: joints, concept: joint limits, category: posture}
  block_to_target_zone: {object: target zone, concept: the goal, category: target}
  height_maintain: {object: height, concept: altitude, category: level}
  # the example point robot (examples/qlap-point-robot)
  obstacle_clearance: {object: crate, concept: boxes, category: obstacle}
  zone_clearance: {object: mud, concept: slow zones, category: obstacle}
  progress: {object: progress, concept: the goal, category: pace}
  path: {object: path, concept: the route, category: course}
