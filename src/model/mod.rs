//! Model initialisation: initial meshes from parametrisations and principal curvature lines,
//! and subdivision for coarse-to-fine optimisation.
