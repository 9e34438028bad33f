//! vtm-sim (placeholder until implemented).
