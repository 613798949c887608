# Phrase banks of the built-in simulated humans (plugins/qlap_humans; docs/humans.md).
#
# Each correction's words are drawn from these lists with the person's seeded generator and
# filled from the scenario's feature metadata, so they work on any domain: {word} becomes the
# first of the feature's `words` (its name, underscores as spaces, when it lists none).
# `hazard` phrases are for features marked `hazard: true` (things to keep away from), `other`
# for the rest. `more` asks for more of the feature (for a hazard: more distance from it),
# `less` for less of it.

# Right request, wrong feature: said about a feature the correction is not about, in the
# direction the hands moved the feature it is about.
misleading:
  more:
    hazard:
      - "Watch out for the {word}."
      - "Stay away from the {word}."
      - "Careful with the {word}!"
      - "Keep clear of the {word}."
    other:
      - "Watch the {word}."
      - "Pay attention to the {word}."
      - "Mind the {word}."
      - "Keep the {word} in mind."
  less:
    hazard:
      - "Don't worry about the {word}."
      - "You can get closer to the {word}."
      - "The {word} is fine."
      - "I don't mind the {word}."
    other:
      - "Don't worry about the {word}."
      - "The {word} doesn't matter."
      - "Less {word}."
      - "Ignore the {word}."

# Right feature, wrong request: the words ask for the opposite of what the hands do.
contradicting:
  more:
    hazard:
      - "Stay away from the {word}."
      - "Keep your distance from the {word}."
      - "Watch out for the {word}."
      - "Avoid the {word}."
    other:
      - "Pay attention to the {word}."
      - "Watch the {word}."
      - "Mind the {word}."
      - "The {word} is important."
  less:
    hazard:
      - "I don't mind the {word}."
      - "Don't worry about the {word}."
      - "You can get closer to the {word}."
      - "The {word} is no problem."
    other:
      - "Don't worry about the {word}."
      - "The {word} doesn't matter."
      - "Ignore the {word}."
      - "Less {word}."

# High-level phrasing that names no feature, as the paper's non-expert participants spoke.
indirect:
  - "Go around it."
  - "Move over a bit."
  - "Not like that."
  - "No, the other way."
  - "Do it like I do."
  - "Swing out wider."
  - "Over there."
  - "That's better."
