# Uniformly random moves.
name: random
