//! The DDS threads' health. rustdds 0.15.1 ended its event-loop and discovery threads when
//! poll() failed with EINTR, which Linux returns after a process is stopped and continued
//! (SIGSTOP/SIGCONT, Ctrl-Z then fg, a debugger) and after a system suspend; the patched copy
//! (vendor/README.md) waits again, and a thread that still ends (another poll error, a panic)
//! leaves the node running on, deaf and mute to the graph: a sim_node that no one hears, an
//! executor that no command reaches. This watches those threads and ends the process when
//! one is gone, so the failure is a crash a launcher or operator sees (exit code
//! [`EXIT_DDS_LOST`]) instead. (Stopping is safe for every node: the arm's own watchdogs act
//! when commands stop.)

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Exit code of a node whose DDS threads died (EX_SOFTWARE).
pub const EXIT_DDS_LOST: i32 = 70;

/// Set once the node is stopping on purpose: the DDS threads end then too.
static STOPPING: AtomicBool = AtomicBool::new(false);

/// Marks the process as stopping (a signal, or the node dropped): no alarm from here on.
pub fn mark_stopping() {
    STOPPING.store(true, Ordering::SeqCst);
}

pub fn stopping() -> bool {
    STOPPING.load(Ordering::SeqCst)
}

/// Threads of this process whose name starts with `prefix` (Linux: /proc/self/task; the
/// kernel keeps the first 15 bytes of a thread's name). None where /proc is unavailable.
pub fn threads_named(prefix: &str) -> Option<usize> {
    let tasks = std::fs::read_dir("/proc/self/task").ok()?;
    Some(
        tasks
            .filter_map(|t| t.ok())
            .filter_map(|t| std::fs::read_to_string(t.path().join("comm")).ok())
            .filter(|name| name.starts_with(prefix))
            .count(),
    )
}

/// rustdds names its threads "RustDDS Participant <n> event loop" and "RustDDS discovery
/// thread".
const RUSTDDS_PREFIX: &str = "RustDDS";

/// Starts the watch once the participant exists; a no-op where threads cannot be listed.
pub fn watch(node_name: String) {
    let Some(baseline) = threads_named(RUSTDDS_PREFIX).filter(|n| *n > 0) else {
        tracing::debug!("DDS thread watch unavailable (no /proc or no rustdds threads)");
        return;
    };
    let spawned = std::thread::Builder::new()
        .name("dds-health".into())
        .spawn(move || loop {
            std::thread::sleep(Duration::from_millis(200));
            if stopping() {
                return;
            }
            let now = threads_named(RUSTDDS_PREFIX).unwrap_or(baseline);
            if now >= baseline {
                continue;
            }
            // A stop on purpose ends them as well: let a signal that caused it be seen.
            std::thread::sleep(Duration::from_millis(100));
            if stopping() {
                return;
            }
            tracing::error!(
                "{node_name}: {} of {baseline} DDS threads have ended (rustdds stops them on a \
                 failed poll() or a panic; the log above says which): this node can no longer \
                 talk to the graph; exiting with code {EXIT_DDS_LOST} so it can be restarted",
                baseline - now
            );
            std::process::exit(EXIT_DDS_LOST);
        });
    if let Err(e) = spawned {
        tracing::warn!("cannot start the DDS thread watch: {e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_are_counted_by_name() {
        let before = threads_named("arm-test-thr").unwrap();
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<()>();
        let t = std::thread::Builder::new()
            .name("arm-test-thread".into())
            .spawn(move || {
                let _ = ready_tx.send(());
                let _ = rx.recv();
            })
            .unwrap();
        // The new thread names itself once it runs: spawn() can return before that (a CI
        // run counted 0 here).
        ready_rx.recv().unwrap();
        assert_eq!(threads_named("arm-test-thr"), Some(before + 1));
        drop(tx);
        t.join().unwrap();
        assert_eq!(threads_named("arm-test-thr"), Some(before));
    }
}
