schema_version: 1
name: slow-zone
title: "Point robot: obstacle, then a slow zone"
domain: point
environment: "A small robot drives east across an open floor. Just ahead of it stands an obstacle (a crate); further on, a patch of mud across its path slows it down to a crawl."
seed: 7
utterances:
  - "Careful."
  - "Watch out for that thing."
  - "Keep away from the crate."
  - "Stay out of the mud."
  - "Go around the obstacle."
  - "Don't drive through the slow zone."
features:
  - name: progress
    description: "How fast the robot moves east towards its goal: 1 at full speed, 0 standing still."
    words: [progress, fast, faster, slow, slower, speed, hurry, goal]
  - name: path
    description: "How close the robot stays to its straight line east: 1 on the line, 0 a full lane width off it."
    words: [path, line, straight, course, route, lane]
  - name: obstacle_clearance
    description: "Distance from the crate: 0 touching it, towards 1 well clear. A larger weight keeps the robot further away."
    words: [obstacle, crate, box, thing]
    hazard: true
  - name: zone_clearance
    description: "Distance from the slow zone (a patch of mud): 0 inside it, towards 1 well clear. A larger weight keeps the robot further away."
    words: [mud, slow zone, zone, patch, puddle]
    hazard: true
weights:
  initial: {progress: 10.0, path: 5.0, obstacle_clearance: 1.0, zone_clearance: 1.0}
  ground_truth: {progress: 10.0, path: 5.0, obstacle_clearance: 20.0, zone_clearance: 15.0}
learning:
  lr: {phri: 0.5}
episode:
  steps: 100
  windows: [[15, 27], [50, 62]]
# ΔΦ of the first correction of this scenario's own episode (seed 7, steps 15-27), what
# `qlap parse` reads words in when given no --dphi: `qlap run point/slow-zone --json` prints it first
# in dphi_per_update.
example_correction:
  dphi: {progress: -1.839309609260594, path: -1.8398778478679354, obstacle_clearance: 3.1733730418523933, zone_clearance: 0.0}
simulation:
  dt: 0.1
  max_speed: 1.0
  start: [0.0, 0.0]
  path_half_width: 1.0
  clearance: 0.5
  obstacle: {centre: [3.0, 0.1], radius: 0.35, jitter: 0.1}
  slow_zone: {x: [6.5, 8.5], y: [-1.5, 0.3], speed_factor: 0.3}
  planner: {horizon: 10, headings: 15, max_turn_deg: 75}
