//! Prints the default `VisionConfig` as TOML (the values of `launch/config/vision.toml`).
fn main() {
    let s = toml::to_string(&vtm_vision::VisionConfig::default()).expect("serialisable");
    print!("{s}");
}
