//! What the soak measures of the host: each process's resident memory, open file
//! descriptors, threads and CPU time from `/proc/<pid>/`, the shared memory a group
//! holds in `/dev/shm`, and whether a series grows ([`growth`]).
//!
//! Growth is judged honestly, not by eye: a least-squares line through the samples
//! after the warm-up gives a slope; the series *grows* when that slope projects
//! more than the allowed relative growth per hour **and** the fitted rise over the
//! measured span exceeds an absolute floor (so that allocator noise of a few pages
//! in a short run is not called a leak). Fewer samples or a shorter span than
//! asked for is *inconclusive*, never a pass in disguise.

use std::path::Path;

/// Clock ticks per second of `/proc/<pid>/stat` times (`sysconf(_SC_CLK_TCK)`, 100 on Linux).
fn clock_ticks_per_s() -> f64 {
    // SAFETY: sysconf has no preconditions.
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if ticks > 0 { ticks as f64 } else { 100.0 }
}

/// One look at one process.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ProcSample {
    /// Process id.
    pub pid: u32,
    /// Resident set size (KiB), `VmRSS`.
    pub rss_kib: u64,
    /// Its anonymous part (KiB), `RssAnon`: the heap and stacks, where a leak shows.
    /// The rest is mapped files and shared memory touched so far (which grows
    /// until every chunk of a segment has been used once, then stays).
    pub rss_anon_kib: u64,
    /// Open file descriptors (entries of `/proc/<pid>/fd`).
    pub fds: u32,
    /// Threads.
    pub threads: u32,
    /// User + system CPU time so far (s).
    pub cpu_s: f64,
    /// Stopped (SIGSTOP) or traced: state `T`/`t`.
    pub stopped: bool,
}

/// `/proc/<pid>/…` could not be read or parsed.
#[derive(Debug, thiserror::Error)]
#[error("/proc/{pid}/{file}: {problem}")]
pub struct ProcError {
    /// The process.
    pub pid: u32,
    /// `status`, `stat` or `fd`.
    pub file: &'static str,
    /// What went wrong.
    pub problem: ProcProblem,
}

/// What was wrong with a `/proc/<pid>/` file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProcProblem {
    /// It could not be read (the process is gone, or it is not ours).
    #[error("{0}")]
    Read(#[from] std::io::Error),
    /// It did not parse.
    #[error(transparent)]
    Parse(#[from] ProcParseError),
}

/// A `/proc/<pid>/status` or `stat` text that does not say what the soak reads.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ProcParseError {
    /// A `status` line is missing.
    #[error("no {0} line (a zombie or kernel thread?)")]
    NoLine(&'static str),
    /// A value is not what the kernel writes.
    #[error("{field} `{value}`: expected {expected}")]
    BadValue {
        /// The field (`VmRSS:`).
        field: &'static str,
        /// What it says.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// The `stat` line has no end of the command name.
    #[error("no `)` after the command name")]
    NoCommandEnd,
    /// A `stat` field is missing.
    #[error("no numeric {0} field")]
    NoField(&'static str),
}

/// `VmRSS`, `RssAnon` (KiB) and `Threads` of a `/proc/<pid>/status` text.
pub fn parse_status(text: &str) -> Result<(u64, u64, u32), ProcParseError> {
    let field = |name: &str| text.lines().find_map(|l| l.strip_prefix(name)).map(str::trim);
    let kib =
        |name: &'static str| -> Result<u64, ProcParseError> {
            let value = field(name).ok_or(ProcParseError::NoLine(name))?;
            value.strip_suffix("kB").map(str::trim).and_then(|n| n.parse::<u64>().ok()).ok_or_else(|| {
                ProcParseError::BadValue { field: name, value: value.to_owned(), expected: "`<number> kB`" }
            })
        };
    let rss_kib = kib("VmRSS:")?;
    let anon_kib = kib("RssAnon:")?;
    let threads = field("Threads:").ok_or(ProcParseError::NoLine("Threads"))?;
    let threads = threads.parse::<u32>().map_err(|_| ProcParseError::BadValue {
        field: "Threads",
        value: threads.to_owned(),
        expected: "a number",
    })?;
    Ok((rss_kib, anon_kib, threads))
}

/// State letter and utime + stime (clock ticks) of a `/proc/<pid>/stat` line.
pub fn parse_stat(text: &str) -> Result<(char, u64), ProcParseError> {
    // The command name is in parentheses and may hold spaces: split after the last ')'.
    let rest = text.rsplit_once(')').map(|(_, r)| r).ok_or(ProcParseError::NoCommandEnd)?;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // After the name: state (3rd field of the line), …, utime (14th), stime (15th).
    let state = fields.first().and_then(|s| s.chars().next()).ok_or(ProcParseError::NoField("state"))?;
    let number = |i: usize, what: &'static str| {
        fields.get(i).and_then(|f| f.parse::<u64>().ok()).ok_or(ProcParseError::NoField(what))
    };
    Ok((state, number(11, "utime")? + number(12, "stime")?))
}

/// Samples process `pid` under `proc_root` (`/proc`).
pub fn sample_process_in(proc_root: &Path, pid: u32) -> Result<ProcSample, ProcError> {
    let dir = proc_root.join(pid.to_string());
    let failed = |file: &'static str| move |problem: ProcProblem| ProcError { pid, file, problem };
    let read = |file: &'static str| std::fs::read_to_string(dir.join(file)).map_err(|e| failed(file)(e.into()));
    let (rss_kib, rss_anon_kib, threads) = parse_status(&read("status")?).map_err(|e| failed("status")(e.into()))?;
    let (state, cpu_ticks) = parse_stat(&read("stat")?).map_err(|e| failed("stat")(e.into()))?;
    let fds = std::fs::read_dir(dir.join("fd")).map_err(|e| failed("fd")(e.into()))?.count() as u32;
    Ok(ProcSample {
        pid,
        rss_kib,
        rss_anon_kib,
        fds,
        threads,
        cpu_s: cpu_ticks as f64 / clock_ticks_per_s(),
        stopped: matches!(state, 'T' | 't'),
    })
}

/// Samples process `pid`.
pub fn sample_process(pid: u32) -> Result<ProcSample, ProcError> {
    sample_process_in(Path::new("/proc"), pid)
}

/// Bytes used on the filesystem of `path` (all of `/dev/shm`, every user's).
pub fn filesystem_used_bytes(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c_path = std::ffi::CString::new(path.as_os_str().as_bytes()).ok()?;
    // SAFETY: a zeroed statvfs is a valid out-parameter; the path is NUL-terminated.
    let mut stat: libc::statvfs = unsafe { core::mem::zeroed() };
    let result = unsafe { libc::statvfs(c_path.as_ptr(), &mut stat) };
    (result == 0).then(|| (stat.f_blocks - stat.f_bfree) as u64 * stat.f_frsize as u64)
}

/// Files and allocated bytes of a set of paths (files that vanished count nothing).
pub fn files_usage<'a>(paths: impl IntoIterator<Item = &'a Path>) -> (u32, u64) {
    use std::os::unix::fs::MetadataExt;
    let mut files = 0;
    let mut bytes = 0;
    for path in paths {
        if let Ok(meta) = std::fs::metadata(path)
            && meta.is_file()
        {
            files += 1;
            // Allocated blocks, not the apparent size: shared memory is sparse until touched.
            bytes += meta.blocks() * 512;
        }
    }
    (files, bytes)
}

/// How strict a growth check is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrowthRule {
    /// Largest allowed fitted growth, % of the series' mean per hour.
    pub max_percent_per_hour: f64,
    /// Fitted rises over the span below this (in the series' unit) always pass.
    pub absolute_floor: f64,
    /// Shortest span (s) of samples after the warm-up for a verdict.
    pub min_span_s: f64,
    /// Fewest samples for a verdict.
    pub min_samples: usize,
}

/// The verdict on one series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Holds.
    Pass,
    /// Broken.
    Fail,
    /// Not enough data to say.
    Inconclusive,
}

impl Verdict {
    /// `pass`, `FAIL`, `inconclusive`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "FAIL",
            Verdict::Inconclusive => "inconclusive",
        }
    }
}

/// What [`growth`] found.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Growth {
    /// Verdict.
    pub verdict: Verdict,
    /// Samples used.
    pub samples: usize,
    /// Their time span (s).
    pub span_s: f64,
    /// Mean value.
    pub mean: f64,
    /// Fitted slope (unit per hour).
    pub slope_per_hour: f64,
    /// Slope as % of the mean per hour.
    pub percent_per_hour: f64,
    /// Fitted rise over the span (unit).
    pub rise: f64,
}

/// Least-squares line through `(t_s, value)` points: `(slope per s, mean value)`.
pub fn fit(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let mean_t = points.iter().map(|p| p.0).sum::<f64>() / n;
    let mean_v = points.iter().map(|p| p.1).sum::<f64>() / n;
    let var_t: f64 = points.iter().map(|p| (p.0 - mean_t).powi(2)).sum();
    if var_t <= 0.0 {
        return None;
    }
    let cov: f64 = points.iter().map(|p| (p.0 - mean_t) * (p.1 - mean_v)).sum();
    Some((cov / var_t, mean_v))
}

/// Judges whether `points` (time in s, value) grow under `rule`.
pub fn growth(points: &[(f64, f64)], rule: &GrowthRule) -> Growth {
    let span_s = match (points.first(), points.last()) {
        (Some(a), Some(b)) => b.0 - a.0,
        _ => 0.0,
    };
    let (slope, mean) = fit(points).unwrap_or((0.0, points.first().map_or(0.0, |p| p.1)));
    let slope_per_hour = slope * 3600.0;
    let percent_per_hour = if mean.abs() > 0.0 { 100.0 * slope_per_hour / mean.abs() } else { 0.0 };
    let rise = slope * span_s;
    let verdict = if points.len() < rule.min_samples || span_s < rule.min_span_s {
        Verdict::Inconclusive
    } else if percent_per_hour > rule.max_percent_per_hour && rise > rule.absolute_floor {
        Verdict::Fail
    } else {
        Verdict::Pass
    };
    Growth { verdict, samples: points.len(), span_s, mean, slope_per_hour, percent_per_hour, rise }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RULE: GrowthRule =
        GrowthRule { max_percent_per_hour: 1.0, absolute_floor: 512.0, min_span_s: 300.0, min_samples: 10 };

    #[test]
    fn status_and_stat_parse_and_malformed_ones_say_why() {
        let status = "Name:\tspoac\nVmPeak:\t  9 kB\nVmRSS:\t   30512 kB\nRssAnon:\t 8000 kB\nThreads:\t7\n";
        assert_eq!(parse_status(status).unwrap(), (30512, 8000, 7));
        assert!(parse_status("Name:\tkworker\n").unwrap_err().to_string().contains("no VmRSS"));
        assert!(
            parse_status("VmRSS:\t12 MB\nThreads:\t1\n").unwrap_err().to_string().contains("expected `<number> kB`")
        );
        assert!(parse_status("VmRSS:\t12 kB\nThreads:\t1\n").unwrap_err().to_string().contains("no RssAnon"));
        let many = "VmRSS:\t12 kB\nRssAnon:\t1 kB\nThreads:\tmany\n";
        assert!(parse_status(many).unwrap_err().to_string().contains("Threads `many`"));
        let stat = "6098 (spoac sim) S 6053 6053 3362 0 -1 4194304 101 0 0 0 250 50 0 0 20 0 1 0 1051891";
        assert_eq!(parse_stat(stat).unwrap(), ('S', 300));
        assert_eq!(parse_stat("7 (a) b) T 1 1 1 0 -1 0 0 0 0 0 1 2").unwrap(), ('T', 3));
        assert!(parse_stat("6098 spoac S").unwrap_err().to_string().contains("no `)`"));
        assert!(parse_stat("6098 (spoac) S 1 2").unwrap_err().to_string().contains("utime"));
    }

    #[test]
    fn this_process_can_be_sampled() {
        let sample = sample_process(std::process::id()).unwrap();
        assert!(sample.rss_kib > 0 && sample.fds >= 3 && sample.threads >= 1 && !sample.stopped);
        let err = sample_process_in(Path::new("/nonexistent-proc"), 1).unwrap_err();
        assert!(err.to_string().starts_with("/proc/1/status"), "{err}");
        assert!(filesystem_used_bytes(Path::new("/dev/shm")).is_some());
    }

    fn series(span_s: f64, start: f64, per_hour: f64, wobble: f64) -> Vec<(f64, f64)> {
        (0..=(span_s as usize))
            .map(|t| {
                let t = t as f64;
                (t, start + per_hour * t / 3600.0 + if (t as u64).is_multiple_of(2) { wobble } else { -wobble })
            })
            .collect()
    }

    #[test]
    fn a_flat_series_passes_and_a_leak_fails() {
        let flat = growth(&series(3600.0, 30_000.0, 0.0, 200.0), &RULE);
        assert_eq!(flat.verdict, Verdict::Pass);
        assert!(flat.percent_per_hour.abs() < 0.1, "{flat:?}");
        // 2 % per hour of 30 MB over an hour: 600 KiB, above the floor.
        let leak = growth(&series(3600.0, 30_000.0, 600.0, 200.0), &RULE);
        assert_eq!(leak.verdict, Verdict::Fail, "{leak:?}");
        assert!((leak.percent_per_hour - 2.0).abs() < 0.1, "{leak:?}");
    }

    #[test]
    fn a_small_rise_in_a_short_run_is_under_the_floor_and_too_little_data_is_inconclusive() {
        // 5 % per hour, but over 10 minutes only 250 KiB: below the 512 KiB floor.
        let short = growth(&series(600.0, 30_000.0, 1500.0, 50.0), &RULE);
        assert_eq!(short.verdict, Verdict::Pass, "{short:?}");
        assert!(short.percent_per_hour > 4.0);
        assert_eq!(growth(&series(100.0, 1.0, 0.0, 0.0), &RULE).verdict, Verdict::Inconclusive);
        assert_eq!(growth(&[], &RULE).verdict, Verdict::Inconclusive);
        assert_eq!(fit(&[(1.0, 2.0), (1.0, 3.0)]), None, "no spread in time");
    }
}
