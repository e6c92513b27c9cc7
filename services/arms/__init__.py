"""Arms from their URDFs: a kinematic chain with batched forward kinematics (urdf_chain), the
presets and the description a user can give (description), and inverse kinematics: UR's
closed form (ur_ik) and a batched damped-least-squares solver for any chain (numeric_ik)."""
