//! climb-plan
