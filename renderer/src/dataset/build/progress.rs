//! Progress bars of a build.

use indicatif::{ProgressBar, ProgressStyle};

/// A progress bar over `len` things called `unit` (hidden unless `show`).
pub(crate) fn progress_bar(show: bool, len: u64, unit: &str) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    let template = format!(
        "{{elapsed_precise}} [{{bar:32}}] {{pos}}/{{len}} {unit} ({{per_sec}}) {{msg}} ETA {{eta}}"
    );
    let style = ProgressStyle::with_template(&template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
    bar.set_style(style);
    bar
}
