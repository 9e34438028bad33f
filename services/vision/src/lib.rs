//! vtm-vision (placeholder until implemented).
