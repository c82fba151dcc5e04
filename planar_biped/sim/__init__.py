"""The full-order closed loop: the paper's controller, a gait's simulation, and a sequence's."""
