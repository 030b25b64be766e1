"""Robot drivers on the driver base: the agent's contract mapped onto the standard interfaces a real arm
and camera already have (no pybullet), and a fake arm that implements those interfaces for tests."""
