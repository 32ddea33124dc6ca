//! Progress bars on stderr (hidden when stderr is not a terminal or in CI).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar of `len` steps with elapsed time and an estimate of the time left.
pub fn bar(len: u64, message: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template(
        "{msg:>12} [{bar:40}] {pos}/{len} · {elapsed_precise} elapsed · ~{eta} left",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    bar.set_style(style);
    bar.set_message(message.to_string());
    bar
}

/// A tick for work whose length `bar` only estimates (an envelope's severity refinement adds
/// runs): the bar grows when the estimate is passed rather than sitting at 100 %.
pub fn growing_tick(bar: &ProgressBar) -> impl Fn() + Sync + '_ {
    move || {
        if bar.position() >= bar.length().unwrap_or(0) {
            bar.inc_length(50);
        }
        bar.inc(1);
    }
}
