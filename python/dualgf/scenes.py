"""User scenes for Navigation and Tracking (the family's scene type, re-exported)."""

from dualgf.families.navigation import Box, Scene, stack_scenes

__all__ = ["Box", "Scene", "stack_scenes"]
