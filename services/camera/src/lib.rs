//! vtm-camera (placeholder until implemented).
