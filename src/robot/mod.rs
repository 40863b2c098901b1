//! Robot model: serial chains from URDF, kinematics, resolved-rate control and the depth estimate.
