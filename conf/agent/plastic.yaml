# PLASTIC-Model: UCT over the true rules and the true team policy (learns nothing).
name: plastic
