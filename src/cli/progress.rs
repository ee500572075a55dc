//! The command line's [`Progress`]: an indicatif bar on stderr when stderr is a terminal,
//! nothing otherwise (a CI log gets no bar noise). The library never draws bars itself.

use indicatif::{ProgressBar, ProgressStyle};

use crate::progress::Progress;

/// A progress bar for one command; each stage ([`Progress::start`]) restarts it.
pub struct Bar {
    bar: ProgressBar,
    unit: &'static str,
    shown: bool,
}

impl Bar {
    /// A bar counting `unit`s (`trials`, `samples`), shown when stderr is a terminal.
    pub fn new(unit: &'static str) -> Bar {
        let shown = std::io::IsTerminal::is_terminal(&std::io::stderr());
        Bar {
            bar: if shown {
                ProgressBar::new(0)
            } else {
                ProgressBar::hidden()
            },
            unit,
            shown,
        }
    }
}

impl Progress for Bar {
    fn start(&self, label: &str, total: usize) {
        let template = format!(
            "{{prefix}} [{{bar:30}}] {{pos}}/{{len}} {} ({{eta}})",
            self.unit
        );
        self.bar.set_style(
            ProgressStyle::with_template(&template)
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        self.bar.set_prefix(label.to_string());
        self.bar.set_length(total as u64);
        self.bar.set_position(0);
    }

    fn advance(&self, n: usize) {
        self.bar.inc(n as u64);
    }

    fn note(&self, line: &str) {
        if self.shown {
            self.bar.println(line);
        } else {
            eprintln!("{line}");
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
