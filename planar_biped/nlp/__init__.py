"""The NLP layer the gait problems are built on: named variables around IPOPT, per-node kernels,
their C source and compiled cache, the stall watch, and the assembly of a result into a gait."""
