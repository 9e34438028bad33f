//! One `[[service]]` of a launch file: name, binary, arguments, restart
//! policy, declared ports and watchdog (a part of [`super::parse`]).

use super::*;

/// One `[[service]]` of [`parse`].
impl Ctx<'_> {
    pub(super) fn service(&mut self, s: &Spanned<RawService>) -> ServiceSpec {
        let line = self.line(s.span());
        let r = s.get_ref();
        let name = r.name.get_ref().clone();
        if !valid_name(&name) {
            let l = self.line(r.name.span());
            self.err(
                LaunchErrorKind::Value,
                l,
                format!("service name {name:?} is not a valid name"),
                "use 1-64 letters, digits, '-' or '_'",
            );
        }
        let binary = self.subst(&r.binary);
        let binary_line = self.line(r.binary.span());
        if binary.trim().is_empty() {
            self.err(
                LaunchErrorKind::Value,
                binary_line,
                format!("service {name:?} has an empty binary"),
                "name a binary such as \"vtm-sim\" or a path",
            );
        }
        let args = r.args.iter().map(|a| self.subst(a)).collect();
        let env = r
            .env
            .iter()
            .map(|(k, v)| (k.clone(), self.subst(v)))
            .collect();
        let policy = self.restart_policy(r, &name, line);
        let publishes = self.ports(&r.publishes);
        let subscribes = self.ports(&r.subscribes);
        let wait_for_file = r
            .wait_for_file
            .as_ref()
            .map(|f| PathBuf::from(self.subst(f)));
        let wait_timeout = Duration::from_secs(
            r.wait_timeout_s
                .as_ref()
                .map(|v| *v.get_ref())
                .unwrap_or(10),
        );
        let watchdog = self.watchdog(r, &name);
        ServiceSpec {
            name,
            line,
            binary,
            binary_line,
            args,
            env,
            policy,
            ends_run: r.ends_run,
            report_last_line: r.report_last_line,
            publishes,
            subscribes,
            wait_for_file,
            wait_timeout,
            fatal_exit_codes: r.fatal_exit_codes.clone(),
            watchdog,
            chaos: r.chaos.unwrap_or(true),
            optional: r.optional,
        }
    }

    fn restart_mode(&mut self, r: &RawService) -> RestartMode {
        match &r.restart {
            None => RestartMode::OnFailure,
            Some(m) => match m.get_ref().as_str() {
                "always" => RestartMode::Always,
                "on-failure" => RestartMode::OnFailure,
                "never" => RestartMode::Never,
                other => {
                    let l = self.line(m.span());
                    self.err(
                        LaunchErrorKind::Value,
                        l,
                        format!("restart = {other:?} is not a restart policy"),
                        "use \"always\", \"on-failure\" or \"never\"",
                    );
                    RestartMode::OnFailure
                }
            },
        }
    }

    /// The restart policy of service `name` (header on `line`), defaults
    /// from [`RestartPolicy::default`].
    fn restart_policy(&mut self, r: &RawService, name: &str, line: usize) -> RestartPolicy {
        let mode = self.restart_mode(r);
        let d = RestartPolicy::default();
        let ms = |v: &Option<Spanned<u64>>, def: Duration| {
            v.as_ref()
                .map(|v| Duration::from_millis(*v.get_ref()))
                .unwrap_or(def)
        };
        let policy = RestartPolicy {
            mode,
            backoff_initial: ms(&r.backoff_ms, d.backoff_initial),
            backoff_max: ms(&r.backoff_max_ms, d.backoff_max),
            max_restarts: r.max_restarts.unwrap_or(d.max_restarts),
            window: r
                .restart_window_s
                .as_ref()
                .map(|v| Duration::from_secs(*v.get_ref()))
                .unwrap_or(d.window),
        };
        if policy.backoff_initial.is_zero() || policy.backoff_max < policy.backoff_initial {
            let l = r
                .backoff_ms
                .as_ref()
                .or(r.backoff_max_ms.as_ref())
                .map(|v| self.line(v.span()))
                .unwrap_or(line);
            self.err(
                LaunchErrorKind::Value,
                l,
                format!(
                    "service {name:?}: backoff must satisfy 0 < backoff_ms <= backoff_max_ms (got {} and {} ms)",
                    policy.backoff_initial.as_millis(),
                    policy.backoff_max.as_millis()
                ),
                "e.g. backoff_ms = 100, backoff_max_ms = 5000",
            );
        }
        if policy.window.is_zero() {
            let l = r
                .restart_window_s
                .as_ref()
                .map(|v| self.line(v.span()))
                .unwrap_or(line);
            self.err(
                LaunchErrorKind::Value,
                l,
                format!("service {name:?}: restart_window_s must be > 0"),
                "e.g. restart_window_s = 60",
            );
        }
        policy
    }

    fn ports(&mut self, v: &Option<Vec<Spanned<RawPort>>>) -> Option<Vec<PortDecl>> {
        v.as_ref().map(|v| {
            v.iter()
                .map(|p| {
                    let line = self.line(p.span());
                    match p.get_ref() {
                        RawPort::Name(t) => PortDecl {
                            topic: t.clone(),
                            type_name: None,
                            line,
                        },
                        RawPort::Typed { topic, type_name } => PortDecl {
                            topic: topic.clone(),
                            type_name: type_name.clone(),
                            line,
                        },
                    }
                })
                .collect()
        })
    }

    fn watchdog(&mut self, r: &RawService, name: &str) -> Option<Duration> {
        match &r.watchdog_ms {
            Some(v) if *v.get_ref() > 0 && *v.get_ref() < 20 => {
                let l = self.line(v.span());
                self.err(
                    LaunchErrorKind::Value,
                    l,
                    format!(
                        "service {name:?}: watchdog_ms = {} is too short to be kept",
                        v.get_ref()
                    ),
                    "use 0 (off) or at least 20, e.g. watchdog_ms = 1000",
                );
                None
            }
            Some(v) if *v.get_ref() > 0 => Some(Duration::from_millis(*v.get_ref())),
            _ => None,
        }
    }
}
