//! vtm-base (placeholder until implemented).
