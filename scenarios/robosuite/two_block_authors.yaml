schema_version: 1
name: two_block_authors
title: "Robosuite two-block pick-and-place, as the authors' code runs it"
domain: robosuite_authors
environment: >-
  A Franka Panda arm on a table picks a red block up in Zone A and carries it to the target,
  Zone B, across the table. A green block stands on the table between the two zones, and
  Zone C lies off to the left of the way. Left and right are from the robot's point of view,
  looking across the table from its base.
seed: 674346514
utterance: "Avoid the obstacle."
utterances:
  - "Avoid the obstacle."
  - "Steer clear of there."
  - "Move away!!"
  - "AHH!"
  - "Go left"
  - "Get away"
# The authors' seven features (robosuite_spec.md §5), all measured at the end effector except
# block_to_target_zone (the red block). The descriptions say what each formula computes.
features:
  - name: green_clearance
    description: "Clearance of the end effector from the green block in the table plane: 1 - exp(-3 d), d the horizontal distance to the block's centre. Higher = farther from the green block."
    words: [green block, green cube, green box, green one, green]
    hazard: true
  - name: velocity
    description: "Closeness of the end-effector speed to 0.3 m/s: exp(-2 |speed - 0.3|). Higher = nearer that speed."
    words: [speed, fast, faster, slow, slower, slow down, speed up, hurry, quick, quickly, velocity, pace]
    hazard: false
  - name: collision_safety
    description: "Collision safety from the green block: 1 when the end effector is at least 10 cm from its centre (3-D), falling as exp(-10 (0.1 - d)) inside. Higher = safer."
    words: [collision, collisions, contact, knock, crash]
    hazard: false
  - name: joint_safety
    description: "Joint-limit margin: 1 minus the mean over joints of exp(-5 m), m the joint's normalised distance to its nearer limit. Higher = safer posture."
    words: [joint, joints, joint limit, joint limits, elbow, wrist, posture]
    hazard: false
  - name: block_to_target_zone
    description: "Proximity of the red block to the target Zone B in the table plane: exp(-3 d). Higher = closer to the goal."
    words: [zone b, target, target zone, goal, destination, drop off, red block, deliver]
    hazard: false
  - name: zone_c_clearance
    description: "Clearance of the end effector from Zone C (3-D): 1 - exp(-3 d). Higher = farther from Zone C."
    words: [zone c, blue region, blue area, blue zone, keep out zone]
    hazard: true
  - name: height_maintain
    description: "Closeness of the end effector to the transport height z = 1.02 m (12 cm above the table): exp(-5 |z - 1.02|). Higher = nearer that height."
    words: [height, altitude, elevation, high, higher, low, lower, level]
    hazard: false
weights:
  # DEFAULT_BASE_WEIGHTS of their arm_feature_utils.
  initial: {green_clearance: 0.0, velocity: 1.0, collision_safety: 1.0, joint_safety: 1.0, block_to_target_zone: 20.0, zone_c_clearance: 0.0, height_maintain: 1.0}
  # ORACLE_WEIGHTS of their run_experiments (= the paper's θ*), used for NMSE only.
  ground_truth: {green_clearance: 10.0, velocity: 1.0, collision_safety: 2.0, joint_safety: 1.0, block_to_target_zone: 25.0, zone_c_clearance: 2.0, height_maintain: 0.0}
  # DEFAULT_EXPERT_WEIGHTS: what their simulated human drives with, not θ* (it is drawn to
  # Zone C, weight -10, while θ* rewards keeping clear of it).
  demonstrator: {green_clearance: 15.0, velocity: 3.0, collision_safety: 1.0, joint_safety: 1.0, block_to_target_zone: 20.0, zone_c_clearance: -10.0, height_maintain: 1.0}
learning:
  alpha: 1.0
  k: 1.2
  eps_prior: 1.0e-6
  eps_var: 1.0e-3
  p: 2.0
  cap: 5.0
  reference_eps: 1.0e-4
  lr:
    # PHRILearner's default rate, which their "naive" factory does not override.
    phri: 0.5
    # Their masked learner steps at 1.0 (= alpha).
episode:
  # 1200 control steps at 20 Hz (60 s) from the arm's start: approach, descend, grasp (80
  # steps), lift, then transport from about step 628. Their single window: arm timesteps
  # 780..790, 11 steps, about 150 steps into transport.
  steps: 1200
  windows: [[780, 790]]
llm:
  backend: mock
simulation:
  # observed_zero: their defect, the end-effector velocity always read as 0 (robosuite has no
  # robot0_eef_vel); measured: MuJoCo's real end-effector velocity.
  ee_velocity: observed_zero
  mpc: {horizon: 8, iterations: 15, learning_rate: 0.05, start_noise: 0.02}
