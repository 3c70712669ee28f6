"""Names and constants shared by every stage: target classes, actions, the robot model.

Everything downstream indexes classes and actions through this module, never by literal strings.
"""

from __future__ import annotations

from typing import Any

# The paper's five COCO target classes. Class index c in [0, 5) is used by Q(I, a, c), rewards, episodes.
TARGET_CLASSES: tuple[str, ...] = ("bed", "chair", "couch", "dining_table", "toilet")
NUM_CLASSES = len(TARGET_CLASSES)

# Context objects: they carry the statistical cues (a sink suggests a bathroom, hence a toilet nearby).
CONTEXT_CLASSES: tuple[str, ...] = (
    "sink", "bathtub", "nightstand", "wardrobe", "counter", "fridge", "stove",
    "tv_stand", "rug", "bookshelf", "plant", "desk", "shower", "coffee_table", "cabinet",
)

ROOM_TYPES: tuple[str, ...] = (
    "entrance", "living_room", "dining_room", "kitchen", "hallway", "bedroom", "bathroom", "office",
)

# Semantic segmentation ids: 0 = structure (floor, walls, ceiling, doors), 1..5 = target classes
# (class index + 1), 6.. = context classes in CONTEXT_CLASSES order.
SEG_BACKGROUND = 0
SEG_TARGET_OFFSET = 1
SEG_CONTEXT_OFFSET = SEG_TARGET_OFFSET + NUM_CLASSES

# Robot actions. The Q-network predicts the first NUM_MOVE_ACTIONS; STOP is the episode-ending action.
ACTIONS: tuple[str, ...] = ("forward", "left", "right", "stop")
FORWARD, LEFT, RIGHT, STOP = 0, 1, 2, 3
NUM_MOVE_ACTIONS = 3

# The robot model of the paper ("Robot Model").
FORWARD_M = 0.25          # metres per forward step
TURN_DEG = 30.0           # degrees per turn; left is counter-clockwise (yaw increases)
AGENT_RADIUS = 0.10       # metres
CAMERA_HEIGHT = 1.25      # metres
HFOV_DEG = 90.0           # horizontal field of view, square images
SUCCESS_DISTANCE = 1.0    # metres, geodesic, from the agent's centre to the nearest instance footprint


def class_index(name: str) -> int:
    """Index of a target class; raises a ValueError that names the unknown class."""
    try:
        return TARGET_CLASSES.index(name)
    except ValueError:
        raise ValueError(f"unknown target class {name!r}; expected one of {TARGET_CLASSES}") from None


def class_of(label: Any) -> int:
    """A class index from an index or a class name."""
    if isinstance(label, str):
        return class_index(label)
    c = int(label)
    if not 0 <= c < NUM_CLASSES:
        raise ValueError(f"target class index must be in [0, {NUM_CLASSES}), got {label!r}")
    return c


def seg_id(category: str) -> int:
    """Segmentation id of a target or context category."""
    if category in TARGET_CLASSES:
        return SEG_TARGET_OFFSET + TARGET_CLASSES.index(category)
    if category in CONTEXT_CLASSES:
        return SEG_CONTEXT_OFFSET + CONTEXT_CLASSES.index(category)
    raise ValueError(f"unknown object category {category!r}")
