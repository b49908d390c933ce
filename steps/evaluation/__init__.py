"""Evaluation against ground truth (coverage, instance counts, metrics tables).

Only evaluation steps read the simulator's ground truth (true geometry, object boxes, navigation
grids); nothing here is fed back into the method's stages.
"""
