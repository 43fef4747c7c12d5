//! SIGINT and SIGTERM as a [`Stop`]: the first asks the runs sharing it to
//! end at their next tick, their recordings finished; a second ends the
//! process at once (exit 128 + the signal's number).

use harness::cosim::Stop;
use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

/// A stop that SIGINT or SIGTERM requests from now on; the signals keep
/// their default action (the process ends) if they cannot be taken over.
pub fn on_signals() -> Stop {
    let stop = Stop::default();
    let mut signals = match Signals::new([SIGINT, SIGTERM]) {
        Ok(signals) => signals,
        Err(e) => {
            eprintln!("warning: SIGINT and SIGTERM will not end runs gracefully: {e}");
            return stop;
        }
    };
    let requests = stop.clone();
    std::thread::spawn(move || {
        for signal in signals.forever() {
            let name = if signal == SIGINT {
                "SIGINT"
            } else {
                "SIGTERM"
            };
            if requests.request(name) {
                eprintln!("{name}: ending the run at its next tick (again to abort)");
            } else {
                std::process::exit(128 + signal);
            }
        }
    });
    stop
}
