//! `vtm-launch`: checks a launch file, then runs and supervises its services.
//!
//! Exit status: 0 run complete (or check passed); 2 bad launch file or usage;
//! 3 time limit reached; 4 a service failed or exceeded its restart budget;
//! 5 a service could not be started; 1 the launcher itself failed;
//! 130 interrupted by SIGINT/SIGTERM.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use std::io::IsTerminal;

use clap::Parser;
use vtm_launch::check::check;
use vtm_launch::file::{load, Overrides};
use vtm_launch::output;
use vtm_launch::supervisor::{install_signal_handler, resolve_binary};
use vtm_launch::{LaunchErrors, LaunchFile, Supervisor};

#[derive(Parser, Debug)]
#[command(
    name = "vtm-launch",
    version,
    about = "Run and supervise the vtm services of a launch file"
)]
struct Cli {
    /// The launch file (format vtm-launch/1), e.g. launch/sim.toml.
    file: Option<PathBuf>,
    /// Only check the launch file, start nothing.
    #[arg(long)]
    check: bool,
    /// With --check: do not look for the services' binaries (they are about
    /// to be built).
    #[arg(long, requires = "check")]
    skip_binaries: bool,
    /// Remove stale iceoryx2 resources of dead nodes, report, and exit.
    #[arg(long)]
    cleanup: bool,
    /// Print the status of a running (or finished) launch from its
    /// launch-status.json (in --run-dir, default $XDG_RUNTIME_DIR/vtm-<namespace> or <tmp>/vtm-<uid>-<namespace>) and exit.
    #[arg(long)]
    status: bool,
    /// Set a launch-file variable (overrides [vars]), e.g. --set world=worlds/small.toml.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Namespace of every service name (VTM_NS).
    #[arg(long)]
    namespace: Option<String>,
    /// Run directory (VTM_RUN_DIR); holds launch-status.json.
    #[arg(long)]
    run_dir: Option<PathBuf>,
    /// Simulated seconds per real second (VTM_TIME_SCALE).
    #[arg(long)]
    time_scale: Option<f64>,
    /// End the run (exit status 3) after this many real seconds; 0: no limit.
    #[arg(long)]
    time_limit: Option<f64>,
    /// Directory of the service binaries (default: next to vtm-launch, then $PATH).
    #[arg(long)]
    bin_dir: Vec<PathBuf>,
    /// Fault injection: SIGKILL or SIGSTOP single services (those with
    /// `chaos = true`, never the simulator) at moments drawn from this seed,
    /// and report at the end what became of each fault.
    #[arg(long, value_name = "SEED")]
    chaos: Option<u64>,
    /// With --chaos: how many faults.
    #[arg(long, value_name = "N", default_value_t = 4, requires = "chaos")]
    faults: usize,
    /// With --chaos: a fault every SECONDS of real time (the first after 3 s), instead of
    /// gaps drawn from 4-12 s (what `launch/vtm soak --chaos-every` uses).
    #[arg(long, value_name = "SECONDS", requires = "chaos")]
    chaos_every: Option<f64>,
    /// How to show the run: `auto` (a progress display when stderr is a
    /// terminal, else prefixed lines), `lines`, or `bar`.
    #[arg(long, value_name = "MODE", default_value = "auto")]
    progress: String,
}

fn report(e: &LaunchErrors) {
    eprintln!("{e}");
}

fn print_status(cli: &Cli) -> ExitCode {
    let ns = cli
        .namespace
        .clone()
        .unwrap_or_else(vtm_shared::topics::namespace);
    let run_dir = cli
        .run_dir
        .clone()
        .unwrap_or_else(|| vtm_runtime::files::default_run_dir(&ns));
    let path = vtm_launch::status::status_path(&run_dir);
    let st = match vtm_launch::status::read_status(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e} (is a launch running? give --run-dir or --namespace)");
            return ExitCode::from(1);
        }
    };
    println!(
        "{} (namespace {}, launcher pid {}): {}{}",
        st.launch_file,
        st.namespace,
        st.launcher_pid,
        st.state,
        st.outcome.map(|o| format!(", {o}")).unwrap_or_default()
    );
    println!(
        "{:<12} {:<9} {:>8} {:>8}  last exit",
        "service", "state", "pid", "restarts"
    );
    for s in &st.services {
        println!(
            "{:<12} {:<9} {:>8} {:>8}  {}",
            s.name,
            s.state,
            s.pid.map(|p| p.to_string()).unwrap_or_else(|| "-".into()),
            s.restarts,
            s.last_exit.as_deref().unwrap_or("-")
        );
    }
    ExitCode::SUCCESS
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    vtm_runtime::runtime::init_logging();
    if cli.cleanup {
        return cleanup();
    }
    if cli.status {
        return print_status(&cli);
    }
    let Some(path) = cli.file.clone() else {
        eprintln!("error: no launch file given (usage: vtm-launch [--check] FILE, or vtm-launch --cleanup)");
        return ExitCode::from(2);
    };
    match load_and_run(&cli, &path) {
        Ok(code) | Err(code) => code,
    }
}

/// `--cleanup`: removes dead nodes' iceoryx2 resources and reports.
fn cleanup() -> ExitCode {
    match vtm_runtime::runtime::cleanup_dead_nodes() {
        Ok(r) => {
            println!(
                "iceoryx2 cleanup: {} alive nodes, {} dead nodes removed, {} could not be removed, {} inaccessible",
                r.alive, r.dead_removed, r.dead_failed, r.inaccessible
            );
            if r.dead_failed > 0 {
                eprintln!(
                    "some dead nodes could not be removed: run as the user that started them"
                );
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// The overrides of the launch file's globals and variables from the command line.
fn overrides(cli: &Cli) -> Result<Overrides, ExitCode> {
    let mut vars = BTreeMap::new();
    for kv in &cli.set {
        match kv.split_once('=') {
            Some((k, v)) if !k.is_empty() => {
                vars.insert(k.to_string(), v.to_string());
            }
            _ => {
                eprintln!("error: --set {kv:?} is not KEY=VALUE");
                return Err(ExitCode::from(2));
            }
        }
    }
    Ok(Overrides {
        vars,
        namespace: cli.namespace.clone(),
        run_dir: cli.run_dir.clone(),
        time_scale: cli.time_scale,
        time_limit_s: cli.time_limit,
    })
}

/// Loads and checks `path`, then either reports (`--check`) or runs it.
fn load_and_run(cli: &Cli, path: &Path) -> Result<ExitCode, ExitCode> {
    let overrides = overrides(cli)?;
    let file = load(path, &overrides).map_err(|e| {
        report(&e);
        ExitCode::from(2)
    })?;
    let checked = check(&file).map_err(|e| {
        report(&e);
        ExitCode::from(2)
    })?;
    let mut bin_dirs = cli.bin_dir.clone();
    if let Some(dir) = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.to_path_buf()))
    {
        bin_dirs.push(dir);
    }
    let mut binaries = Vec::new();
    let mut missing = Vec::new();
    for s in &file.services {
        match resolve_binary(&file.path, s, &bin_dirs) {
            Ok(b) => binaries.push(b),
            Err(e) => missing.push(e),
        }
    }
    if cli.check {
        if !missing.is_empty() && !cli.skip_binaries {
            let names: Vec<_> = file
                .services
                .iter()
                .filter(|s| resolve_binary(&file.path, s, &bin_dirs).is_err())
                .map(|s| s.binary.as_str())
                .collect();
            eprintln!(
                "note: not built yet: {} (cargo build --release, or pass --bin-dir; launch/vtm builds them itself)",
                names.join(", ")
            );
        }
        println!("{}: ok: {}", path.display(), checked.summary());
        return Ok(ExitCode::SUCCESS);
    }
    if !missing.is_empty() {
        report(&LaunchErrors(missing));
        return Err(ExitCode::from(5));
    }
    run(cli, file, binaries)
}

/// Runs a checked launch file whose binaries were all found.
fn run(cli: &Cli, file: LaunchFile, binaries: Vec<PathBuf>) -> Result<ExitCode, ExitCode> {
    // Two launches in one namespace would share topics and run directory and
    // disturb each other: refuse while another launcher of it is alive.
    if let Some(pid) = live_launch(&file.run_dir) {
        eprintln!(
            "error: namespace {:?} is in use by vtm-launch pid {pid} (run dir {}): stop it, or give this run another --namespace",
            file.namespace,
            file.run_dir.display()
        );
        return Err(ExitCode::from(2));
    }
    // Keep this process's own iceoryx2 view in the launch's namespace (set
    // while the process is still single-threaded).
    std::env::set_var("VTM_NS", &file.namespace);
    if let Err(e) = install_signal_handler() {
        eprintln!("error: {e}");
        return Err(ExitCode::from(1));
    }
    let mode = match cli.progress.as_str() {
        "auto" if std::io::stderr().is_terminal() => output::Mode::Progress,
        "auto" | "lines" => output::Mode::Lines,
        "bar" => output::Mode::Progress,
        other => {
            eprintln!("error: --progress {other:?} is not auto, lines or bar");
            return Err(ExitCode::from(2));
        }
    };
    let log_file = file.log_file.clone();
    if let Err(e) = output::init(mode, log_file.as_deref()) {
        eprintln!("error: {e} (set log_file in the launch file to a writable path)");
        return Err(ExitCode::from(1));
    }
    let mut sup = Supervisor::new(file, binaries).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(1)
    })?;
    if let Some(seed) = cli.chaos {
        let mut cfg = vtm_launch::chaos::ChaosConfig::new(seed, cli.faults);
        if let Some(every) = cli.chaos_every {
            if !(every.is_finite() && every >= 1.0) {
                eprintln!("error: --chaos-every {every} must be at least 1 s (a faulted service needs time to come back)");
                return Err(ExitCode::from(2));
            }
            cfg = cfg.every(std::time::Duration::from_secs_f64(every));
        }
        sup.set_chaos(cfg);
    }
    let report = sup.run();
    let complete = report.outcome == vtm_launch::policy::Outcome::Complete;
    for (name, line) in report.last_lines.iter().filter(|_| complete) {
        if !line.is_empty() {
            println!("{line}");
        } else {
            eprintln!("[vtm-launch] {name} printed no summary line");
        }
    }
    if let Some(l) = &log_file {
        eprintln!("[vtm-launch] full log: {}", l.display());
    }
    Ok(ExitCode::from(report.outcome.exit_code() as u8))
}

/// The pid of another live launcher whose status file is in `run_dir`.
fn live_launch(run_dir: &Path) -> Option<u32> {
    let st = vtm_launch::status::read_status(&vtm_launch::status::status_path(run_dir)).ok()?;
    let pid = st.launcher_pid;
    if st.state == "done" || pid == std::process::id() || pid == 0 {
        return None;
    }
    // A zombie or a reused pid of another program does not count.
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let (name, rest) = stat.split_once(") ")?;
    let alive = !rest.starts_with('Z') && !rest.starts_with('X');
    (alive && name.ends_with("(vtm-launch")).then_some(pid)
}
