//! `vtm-world/1` world files (being written).
pub struct World;
