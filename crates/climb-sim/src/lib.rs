//! climb-sim
