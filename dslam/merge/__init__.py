"""2D occupancy-grid merging from the seed papers: objectives (overlap, picture distance, acceptance),
spectra-based merging (Hough), ACO, PSO, brute force, hill climbing, simulated annealing, adaptive random
walk, and Transferable Belief Model cells. Pure maths on arrays: file formats live in :mod:`dslam.io`."""
