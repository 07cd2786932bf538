//! The progress bar of a run, and Ctrl-C: a run stops at the end of the step and closes its log.

use indicatif::{ProgressBar, ProgressStyle};
use sph_cases::runner::Progress;
use sph_engine::prelude::Clock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Set by Ctrl-C (SIGINT) or SIGTERM: runs stop at the end of the step and finish their log.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Ctrl-C or SIGTERM: finish the step, close the log, exit 130. A second one kills at once.
pub fn catch_interrupts() {
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
}

/// A bar by simulated time (in thousandths of t_end: variable steps make step counts unknown),
/// or none (`--quiet`); either stops the run on Ctrl-C.
pub struct Bar {
    show: bool,
    state: Mutex<Option<State>>,
}

struct State {
    bar: ProgressBar,
    t_end: f64,
    t0: Instant,
    last: Instant,
    step0: Option<u64>,
}

impl Bar {
    pub fn new(show: bool) -> Self {
        Bar {
            show,
            state: Mutex::new(None),
        }
    }
}

impl Progress for Bar {
    fn start(&self, t_end: f64) {
        if !self.show {
            return;
        }
        let bar = ProgressBar::new(1000);
        bar.set_style(
            ProgressStyle::with_template("{bar:40.cyan/blue} t = {msg} [{elapsed_precise}]")
                .expect("valid template"),
        );
        *self.state.lock().expect("not poisoned") = Some(State {
            bar,
            t_end,
            t0: Instant::now(),
            last: Instant::now(),
            step0: None,
        });
    }

    fn step(&self, c: &Clock) -> bool {
        if self.show && c.step.is_multiple_of(200) {
            if let Some(s) = self.state.lock().expect("not poisoned").as_mut() {
                let step0 = *s.step0.get_or_insert(c.step);
                if s.last.elapsed().as_millis() >= 100 {
                    s.last = Instant::now();
                    let rate = (c.step - step0) as f64 / s.t0.elapsed().as_secs_f64();
                    s.bar
                        .set_position((1000.0 * c.time / s.t_end).min(1000.0) as u64);
                    s.bar
                        .set_message(format!("{:.4} s, {:.0} steps/s", c.time, rate));
                }
            }
        }
        !INTERRUPTED.load(Ordering::Relaxed)
    }

    fn finish(&self) {
        if let Some(s) = self.state.lock().expect("not poisoned").take() {
            s.bar.finish_and_clear();
        }
    }
}
