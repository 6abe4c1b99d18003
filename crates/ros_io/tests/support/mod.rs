//! Shared by the ros_io test binaries.

/// RustDDS participants alive in this process: each runs one thread named
/// "RustDDS discovery thread" (the kernel keeps the first 15 bytes of a thread name).
pub fn participants_in_process() -> usize {
    std::fs::read_dir("/proc/self/task")
        .expect("/proc/self/task")
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
        .filter(|name| name.starts_with("RustDDS discov"))
        .count()
}
