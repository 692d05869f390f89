"""Re-export of the shared path follower (moved to :mod:`unopush.endpoint.motion`)."""

from unopush.endpoint.motion import Motion, polyline_length

__all__ = ["Motion", "polyline_length"]
