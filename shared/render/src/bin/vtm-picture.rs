//! `vtm-picture`: writes `world.png` (top-down map of a world) and
//! `camera.png` (a rendered camera frame) for people to look at. The map
//! shows the camera pose as a yellow arrow and the ground it sees (up to 8 m
//! ahead) as a dotted yellow outline. The frame shows the world's
//! `[appearance]`, or the look `--appearance` names instead (`none`: the
//! world's own; `random:SEED`; a TOML file with an `[appearance]` table).
//!
//! ```text
//! vtm-picture --world worlds/middle.toml --out out/ [--pose EAST,NORTH,AZIMUTH_DEG]
//!             [--appearance none|random:SEED|FILE.toml]
//! ```

use anyhow::{bail, Context, Result};
use clap::Parser;
use image::RgbImage;
use std::path::PathBuf;
use vtm_render::map::MapCanvas;
use vtm_render::Renderer;
use vtm_world::world::{Appearance, Look};
use vtm_world::{azimuth_to_yaw, CameraModel, Pose2, World};

#[derive(Debug, Parser)]
#[command(about = "Write world.png (map) and camera.png (rendered frame) for a vtm-world/1 file")]
struct Args {
    /// The world file (vtm-world/1 TOML).
    #[arg(long)]
    world: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// Camera pose as EAST,NORTH,AZIMUTH_DEG (metres, metres, degrees clockwise
    /// from north); default: the world's start pose.
    #[arg(long, allow_hyphen_values = true)]
    pose: Option<String>,
    /// Camera calibration (vtm-camera/1); default: the built-in calibration
    /// shipped in launch/config/camera.toml.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Renderer seed (texture, shadows, noise).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Frame sequence number (sensor noise).
    #[arg(long, default_value_t = 0)]
    frame: u64,
    /// Draw the frame under this look instead of the world's own: `none`
    /// (the world's own), `random:SEED` or a TOML file with an
    /// `[appearance]` table (`vtm_world::world::Look`).
    #[arg(long)]
    appearance: Option<String>,
    /// Map scale in pixels per metre.
    #[arg(long, default_value_t = 12.0)]
    px_per_m: f64,
}

fn parse_pose(s: &str) -> Result<Pose2> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("--pose {s:?}: expected EAST,NORTH,AZIMUTH_DEG, e.g. --pose 3.0,0.0,90");
    }
    let mut v = [0.0; 3];
    for (slot, p) in v.iter_mut().zip(&parts) {
        *slot = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .with_context(|| format!("--pose {s:?}: {p:?} is not a finite number"))?;
    }
    Ok(Pose2::new(v[0], v[1], azimuth_to_yaw(v[2])))
}

/// The world's appearance, or the one `--appearance` names.
fn appearance_of(arg: Option<&str>, world: &World) -> Result<Option<Appearance>> {
    let Some(a) = arg else {
        return Ok(world.appearance.clone());
    };
    let look = Look::parse(a).map_err(anyhow::Error::new)?;
    look.appearance_for(world).map_err(anyhow::Error::new)
}

/// One line on the look drawn.
fn describe(a: Option<&Appearance>) -> String {
    let Some(a) = a else {
        return "built-in look (no [appearance])".to_string();
    };
    let origin = a
        .random_seed
        .map_or("[appearance]".to_string(), |s| format!("random:{s}"));
    let t = &a.textures;
    let image = |what: &str, x: &Option<vtm_world::world::appearance::Texture>| {
        x.as_ref().map_or(String::new(), |x| {
            format!(
                "; {what} from {} ({}x{} px per {} m)",
                x.file.display(),
                x.width_px,
                x.height_px,
                t.tile_m
            )
        })
    };
    format!(
        "{origin}: sun at azimuth {:.0} deg, elevation {:.0} deg, overcast {:.2}; {} shadow casters{}{}",
        a.sun.azimuth_deg,
        a.sun.elevation_deg,
        a.sun.overcast,
        a.shadow_casters.len(),
        image("grass", &t.grass),
        image("gravel", &t.gravel)
    )
}

fn main() -> Result<()> {
    let args = Args::parse();
    let mut world = World::load(&args.world).map_err(anyhow::Error::new)?;
    world.appearance = appearance_of(args.appearance.as_deref(), &world)?;
    println!("{}", describe(world.appearance.as_ref()));
    for note in world.notes() {
        println!("{}: {note}", args.world.display());
    }
    let camera = match &args.camera {
        Some(p) => CameraModel::load(p).map_err(anyhow::Error::new)?,
        None => CameraModel::default(),
    };
    let pose = match &args.pose {
        Some(s) => parse_pose(s)?,
        None => world.start_pose(),
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create output directory {}", args.out.display()))?;

    let mut map = MapCanvas::new(&world, args.px_per_m);
    map.draw_world(&world);
    map.view(&pose, &camera, 8.0, [240, 200, 20]);
    map.pose(&pose, [240, 200, 20]);
    let map_path = args.out.join("world.png");
    map.img
        .save(&map_path)
        .with_context(|| format!("cannot write {}", map_path.display()))?;

    let renderer = Renderer::new(&world, &camera, args.seed);
    let mut frame = vec![0u8; renderer.frame_len()];
    renderer.render_into(&pose, args.frame, &mut frame);
    let img = RgbImage::from_raw(renderer.width() as u32, renderer.height() as u32, frame)
        .context("frame buffer does not match the camera size")?;
    let cam_path = args.out.join("camera.png");
    img.save(&cam_path)
        .with_context(|| format!("cannot write {}", cam_path.display()))?;
    println!(
        "wrote {} and {} (pose east {:.2} m, north {:.2} m, azimuth {:.1} deg)",
        map_path.display(),
        cam_path.display(),
        pose.east_m,
        pose.north_m,
        pose.azimuth_deg()
    );
    Ok(())
}
