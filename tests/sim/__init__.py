"""Tests of the plant (palp_sim), the meshes and their generator."""
