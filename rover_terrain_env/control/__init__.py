"""Paths and path-following control: Bezier paths, PID loops, the look-ahead path follower."""

from rover_terrain_env.control.bezier import BezierPath, ClosestPoint
from rover_terrain_env.control.path_follower import (
    SPEED_GAINS,
    DriverCommand,
    FollowerSettings,
    PathFollower,
    TrackingState,
)
from rover_terrain_env.control.pid import PID, PIDGains

__all__ = [
    "PID",
    "SPEED_GAINS",
    "BezierPath",
    "ClosestPoint",
    "DriverCommand",
    "FollowerSettings",
    "PIDGains",
    "PathFollower",
    "TrackingState",
]
