//! vtm-map/1 (being written).
