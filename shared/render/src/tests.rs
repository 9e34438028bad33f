//! Renderer tests against ground truth: pixels projected through the
//! calibration to the world and classified by a plain colour rule.
