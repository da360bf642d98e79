"""The force stages: one module per force, each written once and used by every integrator.

A stage gives its force law as an inlined function of one particle's (or one spring's)
numbers, the loop that adds it to a force array for a chunk of bodies (the general pass of
RK4's stages and the implicit solve), and, where the implicit solve needs it, the terms of
its Jacobian. The fused explicit substep calls the same laws inside its own particle pass.
"""
