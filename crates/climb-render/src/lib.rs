//! climb-render
