# Greedy predators (SPEC.md §2): the nearest free cell next to the prey, along the longer axis first.
name: greedy
cell_order: [right, left, up, down]   # the prey's neighbour cells in the order they are scanned: ties go to the first (the thesis code's order)
