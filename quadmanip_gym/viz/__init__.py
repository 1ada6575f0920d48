"""Seeing it: offscreen rendering and video, and the Rerun recording."""
