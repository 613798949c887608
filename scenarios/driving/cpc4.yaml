schema_version: 1
name: CPC-4
title: "4-lane Cone + Puddle + Cars (CPC-4)"
domain: driving
environment: "A straight four-lane road with many traffic cones, several puddles, and four other cars driving north at constant speeds. The robot car drives north in the third lane from the left."
seed: 674346514
utterance: "Steer clear of the cone."
utterances:
  - "Be careful."
  - "Watch out for that thing."
  - "Stay away from that thing."
  - "Avoid the obstacle."
  - "Stay away from construction zones."
  - "Steer clear of the cone."
features:
  - name: speed_desirability
    description: "How close the car's speed is to the desired speed limit: 1 at the limit, falling off parabolically either side."
    words: [speed, speeding, fast, faster, slow, slower, slow down, speed up, hurry, speed limit, quick, quickly]
    hazard: false
  - name: lane_alignment
    description: "How well the car stays centered in its lane: 1 on a lane center, falling towards 0 at the lane boundary."
    words: [lane, lanes, centered, center, centre, middle, line, lines, swerve, weave]
    hazard: false
  - name: off_road
    description: "Penalty for driving off the road: 1 while the car is within the road boundaries, lower the further it leaves them."
    words: [road, off-road, off road, edge, shoulder, curb, kerb, grass, ditch]
    hazard: false
  - name: cone_distance
    description: "Safe distance from traffic cones: 1 when the car is far from every cone, towards 0 when it gets very close to one."
    words: [cone, cones, traffic cone, traffic cones, construction, construction zone, construction zones, roadwork, roadworks, road works, pylon, pylons]
    hazard: true
  - name: car_distance
    description: "Safe distance from other vehicles: 1 when the car is far from other vehicles, towards 0 when it gets very close to one."
    words: [car, cars, vehicle, vehicles, traffic, truck, other driver, tailgate, tailgating]
    hazard: true
  - name: puddle_distance
    description: "Safe distance from puddles: 1 when the car is far from every puddle, towards 0 when it drives close to or through one."
    words: [puddle, puddles, water, wet, splash, pothole, potholes]
    hazard: true
weights:
  initial: {speed_desirability: 15.0, lane_alignment: 2.5, off_road: 20.0, cone_distance: 1.0, car_distance: 50.0, puddle_distance: 3.0}
  ground_truth: {speed_desirability: 15.0, lane_alignment: 2.5, off_road: 20.0, cone_distance: 40.0, car_distance: 50.0, puddle_distance: 3.0}
learning:
  alpha: 1.0
  k: 1.2
  eps_prior: 1.0e-6
  eps_var: 1.0e-3
  p: 2.0
  cap: 5.0
  reference_eps: 1.0e-4
  lr:
    # The authors' code runs pHRI at 0.5 (the paper and their README say 1.0); 0.5 reproduces their table.
    phri: 0.5
    masked: 1.0
episode:
  steps: 440
  windows: [[45, 55], [85, 95], [125, 135], [165, 175]]
# ΔΦ of the first correction of this scenario's own episode (seed 674346514, steps 45-55; the same
# for every rule): what `qlap parse` reads the words in when given no --dphi.
example_correction:
  dphi: {speed_desirability: 0.3739153574239964, lane_alignment: -1.8875280528560499, off_road: 0.0, cone_distance: 1.190126366215317, car_distance: 0.0, puddle_distance: -0.14039934337751347}
llm:
  backend: mock
simulation:
  # driving spec §2-3: FourLaneConeCarWorld; x grows to the right, cars drive along +y.
  dt: 0.1
  friction: 0.2
  speed_limit: 0.5
  road: {lanes: [-0.1, 0.0, 0.1, 0.2], lane_width: 0.1, left_limit: -0.15, right_limit: 0.25, start_y: -5.0, end_y: 30.0}
  ego: {x: 0.1, y: -0.5, speed: 0.5, heading_deg: 90.0}
  cones:
    - [0.1, 2.0]
    - [0.0, 3.5]
    - [0.1, 4.0]
    - [0.0, 4.5]
    - [0.2, 4.5]
    - [-0.1, 5.5]
    - [0.0, 6.0]
    - [-0.1, 6.0]
    - [-0.1, 8.0]
    - [0.1, 8.0]
    - [0.2, 8.0]
    - [0.0, 8.5]
    - [0.0, 9.0]
    - [-0.1, 9.5]
    - [0.1, 10.0]
    - [0.1, 10.5]
    - [-0.1, 11.0]
    - [0.0, 11.0]
    - [0.1, 13.0]
    - [0.0, 13.0]
    - [0.1, 14.0]
    - [0.2, 14.5]
    - [0.0, 15.0]
    - [-0.1, 15.0]
    - [-0.1, 16.0]
    - [0.0, 16.0]
    - [0.0, 17.0]
    - [0.1, 17.0]
    - [0.2, 18.5]
    - [0.0, 19.5]
    - [0.1, 20.0]
    - [-0.1, 21.0]
  puddles:
    - [0.05, 2.0]
    - [0.05, 1.8]
    - [-0.05, 6.0]
    - [-0.05, 6.0]
    - [-0.01, 8.0]
    - [0.1, 10.0]
    - [-0.1, 12.0]
  # Other cars at constant speed along +y: [x, y, speed].
  cars:
    - [-0.1, 0.5, 0.30]
    - [0.1, 0.8, 0.30]
    - [-0.1, 2.0, 0.30]
    - [0.2, 0.2, 0.35]
  jitter: {cones_from: 4, puddles_from: 2, x: 0.01, y: 0.1}
  planner:
    optimizer: sgd
    horizon: 5
    iterations: 10
    learning_rate: 0.03
    control_bound: 1.5
    warm_start: false
  # The authors' code, not the paper's text (README, "Paper vs the authors' code").
  fidelity:
    learner_sees_cars: false
    planner_friction: 0.0
    float32_headings: true
    speed_feature: northward
    lane_feature: quartic
    off_road_feature: corners
    obstacle_lateral: gap
    obstacle_skip_behind: true
    car_feature: symmetric
