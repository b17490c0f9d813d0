"""The robot as data: the model file into a MultibodyPlant, its structure, couplings."""
