//! The bridge to real YADE: find it, ask its version, run `yade -n -x` (one thread) with a
//! timeout, and report failures with the tail of YADE's own output. `template` renders the
//! scripts it runs.

pub mod template;

pub use template::Template;

use crate::error::DemparError;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The YADE the model (docs/model.md) was measured on and the references were recorded with.
pub const SPEC_VERSION: &str = "2023.02a";

pub const INSTALL_HINT: &str = "install YADE 2023.02a with `apt-get install yade` (Debian/Ubuntu), \
or set DEMPAR_YADE to the yade executable";

#[derive(Debug, Clone)]
pub struct YadeConfig {
    pub program: PathBuf,
    pub scripts_dir: Option<PathBuf>,
    pub timeout: Duration,
    /// Echo the script's `progress:` lines to stderr while it runs.
    pub progress: bool,
    /// How often to echo one (the latest) of them.
    pub progress_every: Duration,
    /// YADE's `-j`: 1 (the default) is the only run-to-run reproducible setting; more only for
    /// timing (`dempar bench --threads`).
    pub threads: u32,
    /// How often a loading run saves a checkpoint to resume from if it is stopped
    /// (`DEMPAR_CHECKPOINT_S`); `None` for none (a timed run).
    pub checkpoint_every: Option<Duration>,
}

/// A loading run's checkpoint interval unless `DEMPAR_CHECKPOINT_S` says otherwise: ten
/// minutes, so that a stopped run of hours loses at most that, for about a second of saving.
pub const CHECKPOINT_EVERY: Duration = Duration::from_secs(600);

/// `DEMPAR_CHECKPOINT_S`: seconds between checkpoints, 0 for none; unset, `CHECKPOINT_EVERY`.
/// Anything but a number of seconds >= 0 is an error, not a silent default.
pub fn checkpoint_every_from_env() -> Result<Option<Duration>, DemparError> {
    let Ok(v) = std::env::var("DEMPAR_CHECKPOINT_S") else {
        return Ok(Some(CHECKPOINT_EVERY));
    };
    let every = v.trim().parse::<f64>().ok().and_then(|s| Duration::try_from_secs_f64(s).ok()).ok_or_else(|| {
        DemparError::Input(format!(
            "DEMPAR_CHECKPOINT_S = {v:?}: expected the seconds between a loading run's checkpoints, ours or YADE's (a number >= 0; 0 for none)"
        ))
    })?;
    Ok(Some(every).filter(|d| !d.is_zero()))
}

impl YadeConfig {
    /// `DEMPAR_YADE` or `yade` on PATH; `DEMPAR_YADE_SCRIPTS` for the template directory.
    pub fn from_env(timeout: Duration, scripts_dir: Option<PathBuf>) -> Self {
        let program = std::env::var_os("DEMPAR_YADE").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("yade"));
        let scripts_dir = scripts_dir.or_else(|| std::env::var_os("DEMPAR_YADE_SCRIPTS").map(PathBuf::from));
        YadeConfig {
            program,
            scripts_dir,
            timeout,
            progress: false,
            progress_every: Duration::from_secs(2),
            threads: 1,
            checkpoint_every: Some(CHECKPOINT_EVERY),
        }
    }

    /// The executable's full path, or an error saying how to install YADE.
    pub fn locate(&self) -> Result<PathBuf, DemparError> {
        let p = &self.program;
        if p.components().count() > 1 {
            return if p.is_file() {
                Ok(p.clone())
            } else {
                Err(DemparError::Engine(format!("YADE not found at {} (DEMPAR_YADE): {INSTALL_HINT}", p.display())))
            };
        }
        let path = std::env::var_os("PATH").unwrap_or_default();
        std::env::split_paths(&path)
            .map(|d| d.join(p))
            .find(|c| c.is_file())
            .ok_or_else(|| DemparError::Engine(format!("YADE (`{}`) is not on PATH: {INSTALL_HINT}", p.display())))
    }

    /// Whether a YADE executable can be found at all.
    pub fn available(&self) -> bool {
        self.locate().is_ok()
    }

    /// `yade --version`, e.g. "2023.02a".
    pub fn version(&self) -> Result<String, DemparError> {
        let exe = self.locate()?;
        // A YADE that hangs on `--version` would hang every command: it gets the timeout too
        // (at most a minute: asking a version takes a second or two).
        let limit = self.timeout.min(Duration::from_secs(60));
        let mut child = Command::new(&exe)
            .arg("--version")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| DemparError::Engine(format!("cannot run {} --version: {e}", exe.display())))?;
        let until = Instant::now() + limit;
        while child.try_wait().map_err(|e| DemparError::Engine(format!("{} --version: {e}", exe.display())))?.is_none()
        {
            if Instant::now() >= until {
                stop(&mut child);
                return Err(DemparError::Engine(format!(
                    "{} --version did not answer within {:.0} s and was stopped",
                    exe.display(),
                    limit.as_secs_f64()
                )));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let out =
            child.wait_with_output().map_err(|e| DemparError::Engine(format!("{} --version: {e}", exe.display())))?;
        let text = String::from_utf8_lossy(&out.stdout);
        let version = text.lines().find_map(|l| l.trim().strip_prefix("Yade version:").map(|v| v.trim().to_string()));
        let version = version.ok_or_else(|| {
            DemparError::Engine(format!(
                "{} --version printed no 'Yade version:' line (got {:?}, stderr {:?})",
                exe.display(),
                text.trim(),
                String::from_utf8_lossy(&out.stderr).trim()
            ))
        })?;
        if version != SPEC_VERSION {
            eprintln!(
                "dempar: warning: {} is YADE {version}; the model and the recorded references are YADE {SPEC_VERSION}",
                exe.display()
            );
        }
        Ok(version)
    }

    /// Runs `yade -n -x script` in `dir`, with stdout and stderr to `yade.stdout`/`yade.stderr`.
    pub fn run_script(&self, script: &Path, dir: &Path) -> Result<(), DemparError> {
        let exe = self.locate()?;
        let open = |name: &str| {
            std::fs::File::create(dir.join(name))
                .map_err(|e| DemparError::Output(format!("{}: cannot create: {e}", dir.join(name).display())))
        };
        let script = std::fs::canonicalize(script).unwrap_or_else(|_| script.to_path_buf());
        let mut cmd = Command::new(&exe);
        let threads = self.threads.max(1);
        cmd.arg("-n").arg(format!("-j{threads}")).arg("-x").arg(&script).current_dir(dir).stdin(Stdio::null());
        cmd.stdout(open("yade.stdout")?).stderr(open("yade.stderr")?);
        // One thread unless asked: the only reproducible setting (docs/model.md 5.5).
        cmd.env("OMP_NUM_THREADS", threads.to_string());
        // Read by the loading script (0: no checkpoints).
        cmd.env("DEMPAR_CHECKPOINT_S", self.checkpoint_every.map_or(0.0, |d| d.as_secs_f64()).to_string());
        // YADE dies with us even when we are killed (it has no other way to learn of it). The
        // spawning thread waits for it, and PR_SET_PDEATHSIG follows that thread.
        crate::interrupt::die_with_parent(&mut cmd, libc::SIGKILL);
        let mut child = cmd.spawn().map_err(|e| DemparError::Engine(format!("cannot start {}: {e}", exe.display())))?;
        let deadline = Instant::now() + self.timeout;
        let (mut last_echo, mut echoed) = (Instant::now(), String::new());
        let status = loop {
            match child.try_wait() {
                Ok(Some(s)) => break s,
                Ok(None) if Instant::now() >= deadline => {
                    // Only the YADE process is signalled (it does not fork). No process-group
                    // kill: procps-ng 4.0.2's `kill -KILL -PGID` killed every process of the
                    // machine when tried here.
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(DemparError::Engine(format!(
                        "YADE timed out after {:.0} s running {} and was killed{}",
                        self.timeout.as_secs_f64(),
                        script.display(),
                        stderr_tail(dir)
                    )));
                }
                Ok(None) if crate::interrupt::received().is_some() => {
                    let sig = crate::interrupt::received().unwrap();
                    stop(&mut child);
                    return Err(DemparError::Interrupted {
                        signal: sig,
                        what: format!("YADE ran {} (YADE stopped too)", script.display()),
                        kept: None,
                    });
                }
                Ok(None) => {
                    if self.progress && last_echo.elapsed() > self.progress_every {
                        last_echo = Instant::now();
                        if let Some(line) = last_progress_line(&dir.join("yade.stdout")) {
                            if line != echoed {
                                eprintln!("yade {line}");
                                echoed = line;
                            }
                        }
                    }
                    std::thread::sleep(Duration::from_millis(20))
                }
                Err(e) => return Err(DemparError::Engine(format!("waiting for YADE: {e}"))),
            }
        };
        if !status.success() {
            // A signal to the whole job (a cancelled Slurm task) may reach YADE before us.
            if let Some(sig) = crate::interrupt::received() {
                return Err(DemparError::Interrupted {
                    signal: sig,
                    what: format!("YADE ran {}", script.display()),
                    kept: None,
                });
            }
            return Err(DemparError::Engine(format!(
                "YADE failed ({}) running {}{}",
                describe(status),
                script.display(),
                stderr_tail(dir)
            )));
        }
        Ok(())
    }
}

/// Stops YADE: SIGTERM, then SIGKILL if it is still there after 5 s. Only the YADE process
/// itself is signalled (it does not fork): procps-ng 4.0.2's `kill -KILL -PGID` killed every
/// process of the machine when tried here.
fn stop(child: &mut std::process::Child) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    let until = Instant::now() + Duration::from_secs(5);
    while Instant::now() < until {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
}

fn describe(s: ExitStatus) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(sig) = s.signal() {
            return format!("killed by signal {sig}");
        }
    }
    format!("exit code {}", s.code().unwrap_or(-1))
}

/// The last `progress:` line of YADE's stdout, read from its last 64 KiB only: an hours-long
/// run's stdout grows without end, and this is read every few seconds.
fn last_progress_line(path: &Path) -> Option<String> {
    use std::io::{Seek, SeekFrom};
    const TAIL: u64 = 64 * 1024;
    let mut f = std::fs::File::open(path).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(TAIL))).ok()?;
    let mut bytes = Vec::new();
    f.read_to_end(&mut bytes).ok()?;
    let text = String::from_utf8_lossy(&bytes);
    // The first line may be cut: a progress line is whole only after a newline (or at the start).
    let whole = if len > TAIL { text.split_once('\n').map_or("", |(_, rest)| rest) } else { &text };
    whole.lines().rev().find(|l| l.starts_with("progress:")).map(str::to_string)
}

/// The last lines of YADE's stderr, for error messages.
pub fn stderr_tail(dir: &Path) -> String {
    let mut s = String::new();
    if let Ok(mut f) = std::fs::File::open(dir.join("yade.stderr")) {
        let _ = f.read_to_string(&mut s);
    }
    let lines: Vec<&str> = s.lines().filter(|l| !l.trim().is_empty()).collect();
    if lines.is_empty() {
        return String::new();
    }
    let tail = &lines[lines.len().saturating_sub(15)..];
    format!("; last lines of YADE's stderr ({}):\n  {}", dir.join("yade.stderr").display(), tail.join("\n  "))
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_last_progress_line_is_found_in_a_long_stdout() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("yade.stdout");
        let mut text = String::from("progress: step 1 first\n");
        while text.len() < 200_000 {
            text.push_str("some other output of YADE's, line after line\n");
        }
        text.push_str("progress: step 9 strain 1e-4\nlast line\n");
        std::fs::write(&p, &text).unwrap();
        assert_eq!(super::last_progress_line(&p).as_deref(), Some("progress: step 9 strain 1e-4"));
        std::fs::write(&p, "progress: step 1 first\nno more\n").unwrap();
        assert_eq!(super::last_progress_line(&p).as_deref(), Some("progress: step 1 first"));
        std::fs::write(&p, "no progress yet\n").unwrap();
        assert_eq!(super::last_progress_line(&p), None);
    }
}
