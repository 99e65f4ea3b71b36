//! What every benchmark prints first: the machine it ran on (the figures are this machine's);
//! and the one percentile rule of their figures.

/// `N CPUs (nproc), <CPU model>, Linux <release>, <memory> GiB` from `/proc`.
pub fn machine() -> String {
    let nproc = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(0);
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").map(|s| s.trim().to_string());
    let mem_gib = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        let kib: f64 = t.lines().find(|l| l.starts_with("MemTotal:"))?.split_whitespace().nth(1)?.parse().ok()?;
        Some(kib / (1024.0 * 1024.0))
    });
    let mut s = format!("{nproc} CPUs (nproc), {cpu}");
    if let Ok(k) = kernel {
        s.push_str(&format!(", Linux {k}"));
    }
    if let Some(m) = mem_gib {
        s.push_str(&format!(", {m:.1} GiB"));
    }
    s
}

/// The `p` quantile (0..=1) of `sorted` (ascending): the sample at rank round((n - 1) p); NaN
/// when empty.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}
