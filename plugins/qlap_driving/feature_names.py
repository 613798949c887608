"""The driving domain's features, in the order of its weight vectors: plain names, apart from
the world module so that registering the domain imports nothing else."""

FEATURES = (
    "speed_desirability",
    "lane_alignment",
    "off_road",
    "cone_distance",
    "car_distance",
    "puddle_distance",
)
