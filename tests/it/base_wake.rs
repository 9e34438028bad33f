//! `vtm-base` wakes on steering: the real binary on a pseudo-terminal whose other end this
//! test serves as the robot (`vtm_sim::ArcosServer`, SIPs every 100 ms). Each steering
//! message is answered by its VEL/RVEL bytes on the port as soon as it arrives, not at the
//! base's next serial tick: with the tick set long (`--serial-tick-ms 250`), a base that only
//! looked for steering on its tick would need about 125 ms a message on average.
//!
//! Every wait is bounded; the test waits on the port's bytes (a reader thread and a channel
//! with a timeout), never on a sleep.

use crate::common::{bin, scratch, unique_ns};
use crate::robot_link::{log_file, Proc};
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::OwnedFd;
use std::process::{Command as Process, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};
use vtm_proto::arcos::{decode_command, ArcosDecoder, ArcosEvent, Command};
use vtm_runtime::ports::Publisher;
use vtm_runtime::runtime;
use vtm_shared::payloads::Steering;
use vtm_shared::topics;
use vtm_sim::{ArcosServer, OdometryErrorModel, RobotLimits, ServerState, SimRobot};
use vtm_world::Pose2;

/// The robot's end of a pseudo-terminal: the ARCOS server and every command it got.
struct Robot {
    master: File,
    from_base: Receiver<Vec<u8>>,
    server: ArcosServer,
    dec: ArcosDecoder,
    t0: Instant,
    _slave: OwnedFd,
}

impl Robot {
    /// Opens a raw pseudo-terminal; returns the robot and the path the base opens.
    fn open() -> (Robot, String) {
        use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};
        let pty = nix::pty::openpty(
            None::<&nix::pty::Winsize>,
            None::<&nix::sys::termios::Termios>,
        )
        .expect("openpty");
        let path = nix::unistd::ttyname(&pty.slave).expect("ttyname of the pty");
        let mut t = tcgetattr(&pty.slave).expect("tcgetattr");
        cfmakeraw(&mut t);
        tcsetattr(&pty.slave, SetArg::TCSANOW, &t).expect("tcsetattr");
        let master = File::from(pty.master);
        let mut reader = master.try_clone().expect("dup the pty master");
        let (tx, from_base) = mpsc::channel();
        std::thread::spawn(move || {
            let mut buf = [0u8; 512];
            while let Ok(n) = reader.read(&mut buf) {
                if n == 0 || tx.send(buf[..n].to_vec()).is_err() {
                    return;
                }
            }
        });
        let robot = SimRobot::new(
            Pose2::new(0.0, 0.0, 0.0),
            RobotLimits::default(),
            OdometryErrorModel::default(),
            3,
        );
        let r = Robot {
            master,
            from_base,
            server: ArcosServer::new(robot, ArcosServer::default_identity()),
            dec: ArcosDecoder::new(),
            t0: Instant::now(),
            _slave: pty.slave,
        };
        (r, path.display().to_string())
    }

    fn now_ns(&self) -> u64 {
        1_000_000_000 + self.t0.elapsed().as_nanos() as u64
    }

    /// Waits at most `wait` for the base's bytes (at most until the next SIP is due), answers
    /// them and sends a SIP when due; returns the commands decoded from what came.
    fn serve(&mut self, wait: Duration) -> Vec<Command> {
        let now = self.now_ns();
        let sip_in = self
            .server
            .next_sip_due_ns()
            .map(|d| Duration::from_nanos(d.saturating_sub(now)))
            .unwrap_or(wait);
        let mut cmds = Vec::new();
        match self.from_base.recv_timeout(wait.min(sip_in)) {
            Ok(bytes) => {
                let reply = self.server.handle_bytes(&bytes, self.now_ns());
                self.master.write_all(&reply).expect("write to the pty");
                for ev in self.dec.consume(&bytes) {
                    if let ArcosEvent::Packet(p) = ev {
                        cmds.extend(decode_command(p.payload()).ok());
                    }
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => panic!("the pty reader stopped"),
        }
        let sip = self.server.poll(self.now_ns());
        self.master.write_all(&sip).expect("write a SIP to the pty");
        cmds
    }

    /// Serves until `done` holds for a command, at most `limit`; false when it never did.
    fn serve_until(&mut self, limit: Duration, mut done: impl FnMut(&Command) -> bool) -> bool {
        let deadline = Instant::now() + limit;
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            if self.serve(left).iter().any(&mut done) {
                return true;
            }
        }
        false
    }
}

fn spawn_base(path: &str, ns: &str, dir: &std::path::Path) -> Proc {
    let mut cmd = Process::new(bin("vtm-base"));
    cmd.args(["--robot", path, "--serial-tick-ms", "250"])
        .env("VTM_NS", ns)
        .env("VTM_RUN_DIR", dir)
        .env_remove("VTM_TIME_SCALE")
        .env_remove("VTM_CLOCK_EPOCH_NS")
        .stdin(Stdio::null())
        .stdout(log_file(dir, "base-out"))
        .stderr(log_file(dir, "base"));
    Proc {
        child: cmd.spawn().expect("start vtm-base"),
        name: "vtm-base",
    }
}

#[test]
fn steering_reaches_the_robot_port_without_waiting_for_the_serial_tick() {
    const MESSAGES: u32 = 40;
    let dir = scratch("base_wake");
    let ns = unique_ns("wake");
    let (mut robot, path) = Robot::open();
    let _base = spawn_base(&path, &ns, &dir);
    let node = runtime::create_node("it-base-wake").expect("node");
    let steer = Publisher::new_in(&node, &topics::STEERING, &ns).expect("steering publisher");
    let deadline = Instant::now() + Duration::from_secs(20);
    while robot.server.state() != ServerState::Open && Instant::now() < deadline {
        robot.serve(Duration::from_millis(50));
    }
    assert!(
        robot.server.state() == ServerState::Open,
        "vtm-base did not connect over {path}; log in {}",
        dir.display()
    );
    let started = Instant::now();
    for k in 1..=MESSAGES {
        // Alternate speeds, so that every message changes the command and makes bytes.
        let mm_s = if k % 2 == 0 { 150 } else { 100 };
        let msg = Steering {
            seq: u64::from(k),
            forward_mps: f64::from(mm_s) / 1000.0,
            mode: 1,
            ..Default::default()
        };
        steer.send(&msg).expect("send steering");
        let arrived = robot.serve_until(Duration::from_secs(5), |c| *c == Command::Vel(mm_s));
        assert!(
            arrived,
            "steering {k} (VEL {mm_s}) never reached the port; log in {}",
            dir.display()
        );
    }
    // A bound on the whole wait, not a latency figure (those are in docs/latency.md): a
    // base that took steering only on its 250 ms tick would need about 5 s for these.
    let took = started.elapsed();
    assert!(
        took < Duration::from_millis(2500),
        "{MESSAGES} steering messages took {took:?} to reach the port: vtm-base does not wake \
         on steering (log in {})",
        dir.display()
    );
}
