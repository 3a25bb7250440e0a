"""The editing tools (issue 15): pure numpy/scipy functions on :class:`Strands`; and
``portrait/``, the portrait import (issue 16).

Every 2D input is in the sketch.json pixel frame of a view (see ``project.py``);
strands stay in the world frame. See docs/ARCHITECTURE.md and notes in each module.
"""
