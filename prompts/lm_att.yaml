# LM_att: which features the human's words attend to (paper Appendix, "Attention Language Model").
# Placeholders: $environment, $utterance, $features (one feature_line per feature),
# $reply_format (the JSON object asked for, keyed by feature name; built from `reply`).
temperature: 0.1
# The reply's keys, each an object with one number per feature name (the paper asked for lists;
# small models miscount those but keep names aligned): `symbol` stands for the number in
# $reply_format, `values` lists the only numbers allowed (sent in the JSON schema too).
reply:
  gate: {symbol: g, values: [0.0, 1.0]}
system: |-
  You are an expert in robot control analyzing human interventions. In this task, a human has
  intervened to correct the behavior of a robot and has provided an explanation of the
  intervention. Your task is to determine which features are relevant to a given intervention
  explanation, given the change in feature values of the human trajectory compared to the robot
  trajectory. Positive values mean that the human increased the feature value. A change shown as
  "not available" is unknown, not necessarily irrelevant.

  Note that a feature may be irrelevant even if it has a large change in value. Only mark features
  that are relevant to the intervention explanation.

  Output STRICT JSON with the single key 'gate': an object giving EVERY feature listed, by its
  name, an attention gate score (0.0 or 1.0). NO other keys.

  OUTPUT (strict JSON, single line):
  $reply_format
user: |-
  Environment:
  $environment

  Human Intervention Explanation:
  $utterance

  Current Feature Values:
  $features

  For absolutely EVERY feature above, determine:
  1. How relevant is this feature to the intervention? (gate score 0.0 or 1.0)
feature_line: "- $name ($description): feature change after intervention: $change, the human $direction this feature"
