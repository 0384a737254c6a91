"""Compiling a plan into MuJoCo models (``mujoco.MjSpec``): the world, the builder in steps, lifts,
stairs, textures and materials, the floor and ceiling copies, geometry helpers."""
