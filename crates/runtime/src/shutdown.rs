//! Clean shutdown on SIGINT and SIGTERM: the signal becomes a future the node awaits,
//! so destructors run and peers are told the node left.

use signal_hook::consts::{SIGINT, SIGTERM};

#[derive(Clone)]
pub struct Shutdown {
    rx: smol::channel::Receiver<i32>,
}

impl Shutdown {
    /// Install the handlers. Call once per process.
    pub fn install() -> std::io::Result<Self> {
        let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
        let (tx, rx) = smol::channel::bounded(4);
        std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || {
                for sig in signals.forever() {
                    crate::dds_health::mark_stopping();
                    if tx.try_send(sig).is_err() {
                        // Nobody is listening any more, or a second signal while stopping.
                        std::process::exit(130);
                    }
                }
            })?;
        Ok(Shutdown { rx })
    }

    /// Resolves with the signal number when SIGINT or SIGTERM arrives.
    pub async fn wait(&self) -> i32 {
        self.rx.recv().await.unwrap_or(SIGTERM)
    }

    pub fn requested(&self) -> bool {
        !self.rx.is_empty()
    }
}
