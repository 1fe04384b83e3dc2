"""Studies built on the simulator: the model options' effects, the paper's experiments."""
