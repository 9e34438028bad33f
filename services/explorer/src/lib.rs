//! vtm-explorer (placeholder until implemented).
