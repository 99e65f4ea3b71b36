//! What every benchmark prints first: the machine it ran on (the figures are this machine's).

/// `N CPUs (nproc), <CPU model>` from `/proc/cpuinfo`.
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
    format!("{nproc} CPUs (nproc), {cpu}")
}
