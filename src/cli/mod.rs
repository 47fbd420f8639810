//! One module per subcommand: its arguments (`Args`) and its `run`.

/// A line on stdout that never panics: `false` when it could not be written. A closed pipe
/// (`apprentice … | head`) is quiet — the reader has what it wanted; another error is named
/// on stderr.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(&format!("{}\n", format_args!($($arg)*)))
    };
}

/// A line on stderr that never panics (a closed stderr loses it, nothing more).
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::cli::write_stderr(&format!("{}\n", format_args!($($arg)*)))
    };
}

pub mod bench;
pub mod ctl;
pub mod decode;
pub mod diag;
pub mod learn;
pub mod plan;
pub mod plot;
pub mod run;
pub mod sim;
pub mod teleop;

use std::io::Write;
use std::path::Path;

/// Exit codes shared by the commands (DESIGN.md contracts).
pub mod exit {
    /// `ctl`: the daemon refused the request (its answer says why).
    pub const REJECTED: u8 = 1;
    /// Bad input: a file, argument or value that cannot be used; the message names it.
    pub const BAD_INPUT: u8 = 2;
    /// `learn`: the learned policy does not reproduce the demonstration (model still written).
    pub const NOT_REPRODUCED: u8 = 3;
    /// `plan`: the destination cannot be reached.
    pub const UNREACHABLE: u8 = 4;
    /// `ctl`, `diag`, `teleop`: no daemon reachable, or no answer in time (EX_UNAVAILABLE).
    pub const UNAVAILABLE: u8 = 69;
    /// A configuration that is refused at start (sysexits EX_CONFIG).
    pub const CONFIG: u8 = 78;
}

/// Writes `text` to stdout and flushes it; see [`outln!`].
pub fn write_stdout(text: &str) -> bool {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => true,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => false,
        Err(e) => {
            write_stderr(&format!(
                "apprentice: cannot write to standard output: {e}\n"
            ));
            false
        }
    }
}

/// Writes `text` to stderr, ignoring a failure; see [`errln!`].
pub fn write_stderr(text: &str) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(text.as_bytes()).and_then(|()| err.flush());
}

/// A whole number option (`--seed`, `--repeats`, …) with a message that says what is
/// expected, where clap would say "invalid digit found in string".
pub fn whole_u64(s: &str) -> Result<u64, String> {
    whole(s, u64::MAX)
}

/// [`whole_u64`] for `u32` options.
pub fn whole_u32(s: &str) -> Result<u32, String> {
    whole(s, u32::MAX.into()).and_then(|v| u32::try_from(v).map_err(|e| e.to_string()))
}

fn whole(s: &str, max: u64) -> Result<u64, String> {
    let t = s.trim();
    let digits = |v: &str| !v.is_empty() && v.bytes().all(|b| b.is_ascii_digit());
    if let Some(rest) = t.strip_prefix('-')
        && digits(rest)
    {
        return Err(format!(
            "`{s}` is negative: a whole number from 0 to {max} is expected"
        ));
    }
    if !digits(t) {
        return Err(format!("`{s}` is not a whole number (0 to {max})"));
    }
    match t.parse::<u64>() {
        Ok(v) if v <= max => Ok(v),
        _ => Err(format!(
            "`{s}` is too large: a whole number from 0 to {max} is expected"
        )),
    }
}

/// An output directory (`--out`) checked before any work is done: created if missing, and
/// written to (a probe file, removed again), so that an unusable one is a bad argument
/// (exit 2) named up front rather than a failure at the end. The message names `flag` and
/// the directory.
pub fn usable_out_dir(flag: &str, dir: &Path) -> Result<(), String> {
    let shown = dir.display();
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => {
            return Err(format!(
                "{flag} `{shown}`: it exists and is not a directory"
            ));
        }
        Ok(_) => {}
        Err(_) => {
            // A file somewhere on the way gives "Not a directory" / "File exists": name it.
            if let Some(file) = dir
                .ancestors()
                .skip(1)
                .find(|a| !a.as_os_str().is_empty() && a.is_file())
            {
                return Err(format!(
                    "{flag} `{shown}`: `{}` exists and is not a directory",
                    file.display()
                ));
            }
            std::fs::create_dir_all(dir).map_err(|e| {
                format!("{flag} `{shown}`: cannot create the output directory: {e}")
            })?;
        }
    }
    let probe = dir.join(format!(".apprentice-probe-{}", std::process::id()));
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(f) => {
            drop(f);
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(format!(
            "{flag} `{shown}`: the directory cannot be written to: {e}"
        )),
    }
}

/// A client's `--config` (`ctl`, `diag`, `teleop`), loaded and checked completely as
/// `apprentice run --check` checks it: a refused file is reported as the daemon reports it,
/// with exit 78, rather than taken apart for its `[ipc]` table only.
pub fn check_client_config(command: &str, config: Option<&Path>) -> Result<(), u8> {
    let Some(path) = config else {
        return Ok(());
    };
    match apprentice::config::Config::load(path) {
        Ok(_) => Ok(()),
        Err(e) => {
            errln!("apprentice {command}: configuration refused:\n{e}");
            Err(exit::CONFIG)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_numbers_say_what_is_expected() {
        assert_eq!(whole_u32("7"), Ok(7));
        assert_eq!(whole_u64(" 0 "), Ok(0));
        let e = whole_u64("-1").unwrap_err();
        assert!(
            e.contains("`-1` is negative") && e.contains("from 0"),
            "{e}"
        );
        let e = whole_u32("99999999999").unwrap_err();
        assert!(e.contains("too large") && e.contains("4294967295"), "{e}");
        let e = whole_u32("x").unwrap_err();
        assert!(e.contains("`x` is not a whole number"), "{e}");
    }

    #[test]
    fn an_output_directory_that_is_a_file_or_cannot_be_written_is_named() {
        let dir = std::env::temp_dir().join(format!("apprentice-outdir-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("afile");
        std::fs::write(&file, "x").unwrap();
        let e = usable_out_dir("--out", &file).unwrap_err();
        assert!(e.contains("exists and is not a directory"), "{e}");
        let e = usable_out_dir("--out", &file.join("sub")).unwrap_err();
        assert!(e.contains("afile` exists and is not a directory"), "{e}");
        // Created when missing, and nothing left behind by the probe.
        let fresh = dir.join("a/b");
        usable_out_dir("--out", &fresh).unwrap();
        assert_eq!(std::fs::read_dir(&fresh).unwrap().count(), 0);
        // /sys takes no new files, not even from root.
        let e = usable_out_dir("--out", Path::new("/sys")).unwrap_err();
        assert!(
            e.contains("`/sys`") && e.contains("cannot be written"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
