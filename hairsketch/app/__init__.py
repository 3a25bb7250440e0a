"""The desktop side of hairsketch: the GPU strand view, its orbit camera and the standalone viewer.

Only this package imports moderngl, glfw or dearpygui (tests/test_layering.py checks it).
"""
