schema_version: 1
name: two_block_long
title: "Robosuite two-block pick-and-place, one-second corrections"
domain: robosuite
environment: >-
  A Franka Panda arm on a table picks a red block up in Zone A and carries it to the target,
  Zone B, straight ahead of it. A fixed green block stands on the straight path between the
  two zones, a little to its right. Zone C, the blue region to the left of the green block,
  is an area to keep out of; going round the green block on the left leads towards it and
  makes the path longer. Left and right are from the robot's point of view, looking across
  the table from its base.
seed: 674346514
utterance: "Avoid the obstacle."
utterances:
  - "Avoid the obstacle."
  - "Steer clear of there."
  - "Move away!!"
  - "AHH!"
  - "Go left"
  - "Get away"
features:
  - name: green_clearance
    description: "Clearance of the carried block from the green block in the table plane: 0 right over it, rising to 1 once 15 cm away (centre to centre). Higher = farther from the green block."
    words: [green block, green cube, green box, green one, green]
    hazard: true
  - name: velocity
    description: "End-effector speed across the table: 0 at rest, rising linearly to 1 at 0.15 m/s (the arm may be commanded at most 0.1 m/s, so about 0.67 at full speed). Higher = faster."
    words: [speed, fast, faster, slow, slower, slow down, speed up, hurry, quick, quickly, velocity, pace]
    hazard: false
  - name: collision_safety
    description: "Collision margin of the carried block from the table top and the green block, measured in 3-D: 1 with at least 8 cm of gap, 0 in contact. Higher = more cautious."
    words: [collision, collisions, contact, table, tabletop, table top, surface, knock]
    hazard: false
  - name: joint_safety
    description: "Joint-limit margin of the arm: the smallest distance of any joint to its limit, 1 with at least 0.8 rad to spare, 0 at a limit. Higher = safer posture."
    words: [joint, joints, joint limit, joint limits, elbow, wrist, posture, overextend, overstretch, contort]
    hazard: false
  - name: block_to_target_zone
    description: "Proximity of the red block to the target Zone B in the table plane: 1 at Zone B's centre, falling linearly to 0 at 40 cm. Higher = closer to the goal."
    words: [zone b, target, target zone, goal, destination, drop off, red block, deliver]
    hazard: false
  - name: zone_c_clearance
    description: "Clearance of the carried block from Zone C, the blue region, in the table plane: about 0 at its centre, 1 once 14 cm from its centre. Higher = farther from Zone C."
    words: [zone c, blue region, blue area, blue zone, keep out zone, keep out area, keep out, no go zone, restricted area, forbidden zone]
    hazard: true
  - name: height_maintain
    description: "Adherence to the nominal transport height (the block 11 cm above the table): 1 at it, falling quadratically to 0 at 10 cm above or below."
    words: [height, altitude, elevation, high, higher, low, lower, level]
    hazard: false
weights:
  # The untaught robot was tuned for an empty table: get the block to Zone B (25) at a steady
  # height (2) and briskly (2), with token weights (1) on the obstacles and on care near
  # them. Five of the seven weights differ from the human's, so the corrections have to teach
  # more than one thing: the green block (1 -> 10), Zone C (1 -> 2), care (1 -> 2), less haste
  # (2 -> 1) and no height preference (2 -> 0). Its MPC carries the block straight over the
  # green block's corner (about 3 cm of gap), which is what the simulated human corrects.
  initial: {green_clearance: 1.0, velocity: 2.0, collision_safety: 1.0, joint_safety: 1.0, block_to_target_zone: 25.0, zone_c_clearance: 1.0, height_maintain: 2.0}
  # The paper's oracle weights (appendix, Robosuite Pick-and-Place Experiment Details).
  ground_truth: {green_clearance: 10.0, velocity: 1.0, collision_safety: 2.0, joint_safety: 1.0, block_to_target_zone: 25.0, zone_c_clearance: 2.0, height_maintain: 0.0}
learning:
  alpha: 1.0
  k: 1.2
  eps_prior: 1.0e-6
  eps_var: 1.0e-3
  p: 2.0
  cap: 5.0
  # No per-rule rates: pHRI and masked step at alpha, as the paper's equations do.
episode:
  # As two_block.yaml, but each correction lasts 20 steps (1 s), about as long as a spoken
  # correction in the paper's pilot study (~1 s of audio) and as the paper's driving windows
  # (11 steps of 0.1 s). Two such windows cover the same stretch, steps 3-43, in which the
  # arm approaches and passes the green block.
  steps: 160
  windows: [[3, 22], [24, 43]]
llm:
  backend: mock
simulation:
  # Metres in robosuite's world frame: table top at z = 0.8, the Panda's base at x = -0.56
  # facing +x, so +y is the robot's left.
  control_freq: 20
  zone_a: {center: [-0.2, 0.0], radius: 0.05}
  zone_b: {center: [0.12, 0.0], radius: 0.06}
  zone_c: {center: [-0.02, 0.14], radius: 0.06}
  red_block: {half_size: [0.02, 0.02, 0.02]}
  # Zone C is the paper's blue region: on the left, where the detour round the green block
  # goes, so a correction that clears the green block pays for it in Zone C clearance.
  # The green block sits 3 cm right of the straight path, so going round on the left is the
  # shorter way and the untaught robot passes over its left edge.
  green_block: {center: [-0.04, -0.03], half_size: [0.025, 0.025, 0.03]}
  jitter: {red_block: 0.01, green_block: 0.005}
  transport: {height: 0.11, speed: 0.1, arrive_tolerance: 0.015}
  features: {green_radius: 0.15, zone_c_radius: 0.14, collision_margin: 0.08, joint_margin: 0.8, target_range: 0.4, height_tolerance: 0.1, velocity_cap: 0.15}
  mpc: {horizon: 10, iterations: 30}
  ee_model: {damping: 0.55, gain: 0.255}
