//! The simulated source: frames rendered from the true pose straight into
//! the loaned shared-memory sample.

use std::mem::MaybeUninit;

use vtm_render::{Exposure, FrameSizeError, Renderer};
use vtm_runtime::ports::FillFrame;
use vtm_shared::payloads::{FRAME_HEIGHT_PX, FRAME_WIDTH_PX};
use vtm_world::camera::CameraModel;
use vtm_world::geometry::Pose2;

use crate::{CameraError, CameraErrorKind};

/// Checks that a camera calibration is of the size every frame on
/// `camera/frame` has (640x480). Another size is a clear error: the renderer
/// would draw frames of another length, and vision would project pixels with
/// the wrong model.
pub fn check_calibration_size(camera: &CameraModel) -> Result<(), CameraError> {
    let (w, h) = (camera.width_px(), camera.height_px());
    if (w, h) != (FRAME_WIDTH_PX, FRAME_HEIGHT_PX) {
        return Err(CameraError::new(
            CameraErrorKind::BadSize,
            format!(
                "the camera calibration is {w}x{h} but camera/frame carries \
                 {FRAME_WIDTH_PX}x{FRAME_HEIGHT_PX} frames: calibrate the camera at \
                 {FRAME_WIDTH_PX}x{FRAME_HEIGHT_PX} (width_px, height_px and the intrinsics)"
            ),
        ));
    }
    Ok(())
}

/// One frame of the renderer, seen from `pose` under the auto-exposure
/// state `exposure` (`vtm_render::AutoExposure`; ignored without
/// auto-exposure), for
/// [`vtm_runtime::ports::FramePublisher::publish_filled`].
pub struct RenderedFrame<'a> {
    pub renderer: &'a Renderer,
    pub pose: Pose2,
    pub seq: u64,
    pub exposure: Exposure,
}

// SAFETY: `Renderer::render_exposed_into_uninit` returns Ok only for a
// buffer of exactly its frame length, after writing every byte of it (tested
// in vtm-render: `uninit_variant_writes_the_same_frame`,
// `uninit_variant_refuses_a_buffer_of_another_size`,
// `a_running_auto_exposure_starts_settled_and_lags_by_the_time_between_frames`).
unsafe impl FillFrame for RenderedFrame<'_> {
    type Error = FrameSizeError;
    fn fill(self, buf: &mut [MaybeUninit<u8>]) -> Result<(), FrameSizeError> {
        self.renderer
            .render_exposed_into_uninit(&self.pose, self.seq, self.exposure, buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vtm_world::camera::CameraCalibration;

    #[test]
    fn a_calibration_of_another_size_is_a_clear_error() {
        let cal = CameraCalibration {
            width_px: 800,
            height_px: 600,
            ..*CameraModel::default().calibration()
        };
        let e = check_calibration_size(&CameraModel::new(cal).unwrap()).unwrap_err();
        assert_eq!(e.kind, CameraErrorKind::BadSize);
        assert!(e.to_string().contains("800x600"), "{e}");
        assert!(e.to_string().contains("640x480"), "{e}");
        check_calibration_size(&CameraModel::default()).unwrap();
    }
}
