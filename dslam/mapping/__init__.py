"""The team's map: dynamic point removal (frame to frame and across robots), the voxel-filtered global
point map anchored to keyframes, and the global 2.5D height map."""
