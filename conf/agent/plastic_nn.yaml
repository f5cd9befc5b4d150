# PLASTIC-Model(NN): UCT over the true rules and a learned teammate model.
name: plastic_nn
