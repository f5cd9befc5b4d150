# Teammate-aware predators (SPEC.md §2): the four cells around the prey assigned farthest predator first, then a path there.
name: aware
cell_order: [right, left, up, down]   # the prey's neighbour cells in the order they are scanned: ties go to the first (the thesis code's order)
held_destination: approach   # a destination another predator stands on: approach (head there, enter once it is vacated; the thesis code) or random (a random move)
path: thesis                 # thesis: the thesis code's A* first step (adhoc_torchrl/thesis_path.py); shortest: a shortest path, ties in action order
