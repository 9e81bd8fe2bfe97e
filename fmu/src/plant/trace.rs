//! Where the Newton solver's trace goes: nowhere (the default), or a sink the caller gives
//! [`super::Plant::step_to_traced`], one line per event (an iteration's residual, a
//! refactorisation and why, a factorisation's cost, an increment, a failed attempt). The FMU
//! passes the lines to the importer's logger under its `logNewton` category; the Rust examples
//! print them. The plant itself writes nothing anywhere.
//!
//! A line is formatted only when there is a sink, so a plant without one does no work for it.

/// The trace sink of one [`super::Plant::step_to_traced`] call.
pub(crate) struct Trace<'a> {
    sink: Option<&'a mut dyn FnMut(&str)>,
}

impl<'a> Trace<'a> {
    /// No trace.
    pub(crate) fn off() -> Self {
        Trace { sink: None }
    }

    /// Every line to `sink`.
    pub(crate) fn to(sink: &'a mut dyn FnMut(&str)) -> Self {
        Trace { sink: Some(sink) }
    }

    /// Passes the line `line()` makes to the sink; `line` is not called without one.
    pub(crate) fn line(&mut self, line: impl FnOnce() -> String) {
        if let Some(sink) = self.sink.as_mut() {
            sink(&line());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_reach_the_sink_and_are_not_formatted_without_one() {
        let mut got = Vec::new();
        {
            let mut sink = |l: &str| got.push(l.to_string());
            let mut t = Trace::to(&mut sink);
            t.line(|| "a".into());
            t.line(|| format!("b {}", 1));
        }
        assert_eq!(got, ["a", "b 1"]);
        let mut off = Trace::off();
        off.line(|| panic!("formatted without a sink"));
    }
}
