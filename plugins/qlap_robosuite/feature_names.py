"""The robosuite domain's features, in the order of its weight vectors: plain names, apart from
the config module so that registering the domain imports nothing else."""

FEATURES = (
    "green_clearance",
    "velocity",
    "collision_safety",
    "joint_safety",
    "block_to_target_zone",
    "zone_c_clearance",
    "height_maintain",
)
