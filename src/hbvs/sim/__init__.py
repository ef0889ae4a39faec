"""Simulation: a virtual world (scene, camera, robot pose), its sensors and its drive."""
