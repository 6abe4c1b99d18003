//! Child node processes of `anseroids launch`: spawning `anseroids node ...`, prefixing and
//! logging their output, signals and bounded waits.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::Context as _;

/// One running node.
pub struct NodeProc {
    /// Display name, e.g. `cf1/anseroid`.
    pub name: String,
    child: Child,
    /// Set once the node printed a line starting with `READY`.
    pub ready: Arc<AtomicBool>,
    /// Lines starting with `TRANSPORT_RESTARTED` the node printed (its middleware died and it
    /// made a fresh one in-process).
    pub transport_restarts: Arc<AtomicUsize>,
    /// Exit status once reaped.
    pub status: Option<ExitStatus>,
    /// The exit was reported (unexpected death) or expected (shutdown).
    pub reported: bool,
    pumps: Vec<JoinHandle<()>>,
}

/// Copies `src` line by line to our stdout/stderr as `[name] line` and to `log`; flags `ready`
/// on a `READY` line and counts `TRANSPORT_RESTARTED` lines.
fn pump(
    name: String,
    src: impl Read + Send + 'static,
    to_stderr: bool,
    log: Arc<Mutex<File>>,
    (ready, restarts): (Arc<AtomicBool>, Arc<AtomicUsize>),
) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let mut r = BufReader::new(src);
        let mut buf = Vec::new();
        loop {
            buf.clear();
            match r.read_until(b'\n', &mut buf) {
                Ok(0) | Err(_) => break,
                Ok(_) => {}
            }
            let line = String::from_utf8_lossy(&buf);
            let line = line.trim_end_matches(['\n', '\r']);
            if line.starts_with("READY") {
                ready.store(true, Ordering::SeqCst);
            }
            if line.starts_with("TRANSPORT_RESTARTED") {
                restarts.fetch_add(1, Ordering::SeqCst);
            }
            if to_stderr {
                eprintln!("[{name}] {line}");
            } else {
                println!("[{name}] {line}");
            }
            if let Ok(mut f) = log.lock() {
                let _ = writeln!(f, "{line}");
            }
        }
    })
}

/// Log file of node `name` under `logs`: `logs/<name>.log` (`cf1/anseroid` →
/// `logs/cf1/anseroid.log`).
pub fn log_path(logs: &Path, name: &str) -> PathBuf {
    logs.join(format!("{name}.log"))
}

/// Starts `exe node <kind> <args...>` (with an empty `kind`: `exe <args...>`, a node's own
/// binary) on ROS domain `domain_id`, in its own process group
/// (so a terminal Ctrl-C reaches only the launcher, which then stops the nodes in order) and
/// with SIGTERM as parent-death signal (so the nodes do not outlive a killed launcher).
pub fn spawn(
    exe: &Path,
    name: &str,
    kind: &str,
    args: &[String],
    domain_id: u16,
    logs: &Path,
) -> anyhow::Result<NodeProc> {
    let path = log_path(logs, name);
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let log = Arc::new(Mutex::new(
        File::create(&path).with_context(|| format!("creating {}", path.display()))?,
    ));
    let mut cmd = Command::new(exe);
    if !kind.is_empty() {
        cmd.arg("node").arg(kind);
    }
    cmd.args(args)
        .env("ROS_DOMAIN_ID", domain_id.to_string())
        // Plain text in DIR/logs (tracing colours by default even into a pipe).
        .env("NO_COLOR", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    {
        use std::os::unix::process::CommandExt;
        cmd.process_group(0);
        // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
    }
    let mut child = cmd
        .spawn()
        .with_context(|| format!("starting {name} ({} node {kind})", exe.display()))?;
    let ready = Arc::new(AtomicBool::new(false));
    let transport_restarts = Arc::new(AtomicUsize::new(0));
    let flags = || (ready.clone(), transport_restarts.clone());
    let mut pumps = Vec::new();
    if let Some(out) = child.stdout.take() {
        pumps.push(pump(name.into(), out, false, log.clone(), flags()));
    }
    if let Some(err) = child.stderr.take() {
        pumps.push(pump(name.into(), err, true, log, flags()));
    }
    Ok(NodeProc {
        name: name.into(),
        child,
        ready,
        transport_restarts,
        status: None,
        reported: false,
        pumps,
    })
}

impl NodeProc {
    /// OS process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Reaps the child if it exited; returns its status.
    pub fn poll(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            if let Ok(Some(s)) = self.child.try_wait() {
                self.status = Some(s);
            }
        }
        self.status
    }

    /// Sends `sig` (e.g. `libc::SIGINT`) unless the child was reaped.
    pub fn signal(&mut self, sig: i32) {
        if self.poll().is_none() {
            if let Ok(pid) = i32::try_from(self.child.id()) {
                // SAFETY: plain kill(2) on our own un-reaped child.
                unsafe {
                    libc::kill(pid, sig);
                }
            }
        }
    }

    /// Waits until the child exits or `timeout` passes; returns its status if it exited.
    pub fn wait_for(&mut self, timeout: Duration) -> Option<ExitStatus> {
        let end = Instant::now() + timeout;
        loop {
            if let Some(s) = self.poll() {
                return Some(s);
            }
            if Instant::now() >= end {
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGKILLs the child and reaps it.
    pub fn kill(&mut self) -> Option<ExitStatus> {
        if self.poll().is_none() {
            let _ = self.child.kill();
            if let Ok(s) = self.child.wait() {
                self.status = Some(s);
            }
        }
        self.status
    }

    /// Waits for the output threads (after exit) so every line is logged.
    pub fn join_output(&mut self) {
        for h in self.pumps.drain(..) {
            let _ = h.join();
        }
    }
}

/// Stops a group of nodes: SIGINT to all, wait up to `timeout` for each, then SIGKILL the
/// stragglers. Returns the names that had to be killed.
pub fn stop_group(procs: &mut [&mut NodeProc], timeout: Duration) -> Vec<String> {
    for p in procs.iter_mut() {
        p.signal(libc::SIGINT);
    }
    let end = Instant::now() + timeout;
    let mut killed = Vec::new();
    for p in procs.iter_mut() {
        let left = end.saturating_duration_since(Instant::now());
        if p.wait_for(left).is_none() {
            tracing::warn!(node = %p.name, "did not stop within {:?} of SIGINT: SIGKILL", timeout);
            p.kill();
            killed.push(p.name.clone());
        }
        p.reported = true;
    }
    killed
}

/// `ExitStatus` in words: `exit code 1`, `signal 9 (SIGKILL)`.
pub fn describe(s: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (s.code(), s.signal()) {
        (Some(6), _) => "exit code 6 (start-up stalled in the middleware)".into(),
        (Some(7), _) => "exit code 7 (DDS transport dead)".into(),
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(sig)) => {
            let n = match sig {
                libc::SIGINT => " (SIGINT)",
                libc::SIGKILL => " (SIGKILL)",
                libc::SIGTERM => " (SIGTERM)",
                libc::SIGSEGV => " (SIGSEGV)",
                libc::SIGABRT => " (SIGABRT)",
                _ => "",
            };
            format!("signal {sig}{n}")
        }
        _ => "unknown status".into(),
    }
}

/// CPU time (user + system) of process `pid` so far, s, from `/proc/<pid>/stat`; `None` once
/// the process is gone.
pub fn cpu_seconds(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the parenthesised command name (which may contain spaces).
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime, stime are fields 14 and 15 of the full line (11, 12 after the name, 0-based).
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    Some(ticks / if hz > 0 { hz as f64 } else { 100.0 })
}
