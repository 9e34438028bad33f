//! `vtm-record`: recordings of the pipeline's topics as MCAP, their replay,
//! and the live Foxglove view.
//!
//! The pure parts live here, as plain types and functions (no clock, no
//! iceoryx2): [`channels`] is the channel table and the conversion of each
//! payload into MCAP records under schemas Foxglove shows (`foxglove.RawImage`
//! or `foxglove.CompressedImage`, `foxglove.PoseInFrame`,
//! `foxglove.FrameTransform`, `foxglove.SceneUpdate` for the map, drawn by
//! [`scene`], JSON with a JSON schema for the rest);
//! [`ros2`] is the `ros2` profile's (`--profile ros2`: ROS 2 messages in
//! CDR under `ros2msg` schemas, for `ros2 bag` and `rosbags`), and
//! [`profile`] picks one of the two for every payload;
//! [`writer`] writes them as chunked, compressed MCAP to any `Write + Seek`;
//! [`reader`] decodes a recording's bytes back into the pipeline's payload
//! types (sans-io), naming the file and the byte offset of whatever is
//! corrupt, truncated, unknown or of the wrong size (foxglove profile only:
//! a `ros2` recording is refused by name); [`replay`] is the feeder's policy (what
//! `--replace` publishes, the `--rate K` schedule, the `--step` handshake
//! with vision and the explorer); [`origin`] says which web pages may open
//! the live view (the handshake's `Origin` header) and which `--host` is
//! this machine only.
//!
//! Four shell modules, used only by the binaries (and the tests):
//! [`taps`] subscribes to every topic and hands over what arrived as
//! records; [`map_file`] watches the explorer's `map.json`; [`recording`]
//! opens a recording and feeds its bytes to the reader; [`front`] is the
//! live view's front door, the `Origin` check before the Foxglove server
//! (its request-head check, [`front::inspect`], pure).
//!
//! Three binaries wire them: `vtm-record` (subscribes to every topic, writes
//! the file), `vtm-replay` (the recorded-data feeder that stands in for
//! `vtm-camera`, or for `vtm-camera` and `vtm-base`) and `vtm-view` (the
//! Foxglove WebSocket server on a running pipeline).

pub mod annotations;
pub mod channels;
pub mod front;
pub mod map_file;
pub mod origin;
pub mod profile;
pub mod reader;
pub mod recording;
pub mod replay;
pub mod ros2;
pub mod scene;
pub mod steering_compat;
pub mod taps;
pub mod writer;
