"""What the tests and the benchmarks measure the package against, shared by both:
``reference`` (the pure-Python pursuit rules and teams), ``sequential_uct`` (the plain
one-playout-at-a-time search), ``tabular_mdps`` (small MDPs with exact action values)
and ``play`` (seeded episodes and the states a team visits). Each is written apart
from the code it checks, so that the two agree only where both are right."""
