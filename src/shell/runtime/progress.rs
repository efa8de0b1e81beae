//! A progress bar on stderr for long offline runs (`replay`), drawn only when stderr is a
//! terminal and redrawn at most once per percent.

use std::io::{IsTerminal, Write};

/// A percent bar: `label [#####     ] 42%`.
#[derive(Debug)]
pub struct Progress {
    label: String,
    total: u64,
    shown: Option<u64>,
    enabled: bool,
}

impl Progress {
    /// A bar for `total` units; silent unless stderr is a terminal.
    pub fn new(label: &str, total: u64) -> Self {
        Self {
            label: label.to_string(),
            total: total.max(1),
            shown: None,
            enabled: std::io::stderr().is_terminal(),
        }
    }

    /// The bar text for `done` units (pure, for tests).
    pub fn render(label: &str, done: u64, total: u64) -> String {
        let pct = (done.min(total) * 100 / total.max(1)) as usize;
        let filled = pct * 30 / 100;
        format!("{label} [{}{}] {pct:>3}%", "#".repeat(filled), " ".repeat(30 - filled))
    }

    /// Record progress; redraws when the percentage changed.
    pub fn update(&mut self, done: u64) {
        if !self.enabled {
            return;
        }
        let pct = done.min(self.total) * 100 / self.total;
        if self.shown == Some(pct) {
            return;
        }
        self.shown = Some(pct);
        let mut err = std::io::stderr().lock();
        let _ = write!(err, "\r{}", Self::render(&self.label, done, self.total));
        let _ = err.flush();
    }

    /// Erase the bar.
    pub fn finish(&mut self) {
        if self.enabled && self.shown.is_some() {
            let _ = write!(std::io::stderr(), "\r{}\r", " ".repeat(self.label.len() + 40));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_fills_in_proportion() {
        assert_eq!(Progress::render("replay", 0, 10), format!("replay [{}]   0%", " ".repeat(30)));
        assert_eq!(
            Progress::render("replay", 5, 10),
            format!("replay [{}{}]  50%", "#".repeat(15), " ".repeat(15))
        );
        assert_eq!(Progress::render("r", 20, 10), format!("r [{}] 100%", "#".repeat(30)));
    }
}
