//! The importer's logger (FMI 2.0 section 2.1.5, `fmi2CallbackLogger`) used right: a
//! pre-formatted message with `%` escaped as `%%` (the callback is printf-like), the
//! `componentEnvironment` the importer gave, a category that is never NULL, and
//! `fmi2SetDebugLogging` honoured per category. A model logs under its own declared categories
//! through a [`ModelLog`], which [`crate::Model::do_step_with_log`] receives.

use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_void, CString};

use crate::ffi::{LoggerFn, Status};

/// Escapes `%` as `%%` so a printf-style logger prints the message verbatim.
pub fn escape_percent(message: &str) -> String {
    message.replace('%', "%%")
}

fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{FFFD}")).expect("interior NULs were replaced")
}

/// The category a message of this status is logged under.
pub fn category_for(status: Status) -> &'static str {
    match status {
        Status::Ok | Status::Pending => "logEvents",
        Status::Warning => "logStatusWarning",
        Status::Discard => "logStatusDiscard",
        Status::Error => "logStatusError",
        Status::Fatal => "logStatusFatal",
    }
}

/// One instance's logger: callback, environment, instance name, and which categories are on.
pub struct Logger {
    callback: Option<LoggerFn>,
    environment: *mut c_void,
    instance_name: CString,
    categories: Vec<(String, CString, bool)>,
    /// While a call runs on the instance's own thread: the messages (status, category, text)
    /// held back to be passed on from the importer's thread, in order.
    deferred: RefCell<Option<Vec<(Status, String, String)>>>,
}

// SAFETY: the environment pointer is only handed back to the importer's logger, which the
// FMI standard requires to accept it from whichever thread uses the instance.
unsafe impl Send for Logger {}

impl Logger {
    /// A logger over the importer's callback (None: messages are dropped).
    pub fn new(
        callback: Option<LoggerFn>,
        environment: *mut c_void,
        instance_name: &str,
        logging_on: bool,
        category_names: &[&str],
    ) -> Self {
        Logger {
            callback,
            environment,
            instance_name: c_string(instance_name),
            categories: category_names
                .iter()
                .map(|n| (n.to_string(), c_string(n), logging_on))
                .collect(),
            deferred: RefCell::new(None),
        }
    }

    /// Holds messages back until [`Logger::flush`]: a call running on the instance's own
    /// thread logs this way, so that the importer's logger is only ever called on the thread
    /// that called the FMU (an importer's logger may keep per-thread state, or, in a Java or
    /// Python host, need the calling thread to be attached to its runtime).
    pub fn defer(&self) {
        self.deferred.borrow_mut().get_or_insert_with(Vec::new);
    }

    /// Passes on the messages held back since [`Logger::defer`], in order, and logs directly
    /// again.
    pub fn flush(&self) {
        let held = self.deferred.borrow_mut().take();
        for (status, category, message) in held.into_iter().flatten() {
            self.log_in(status, &category, &message);
        }
    }

    /// `fmi2SetDebugLogging`: with no categories, switch every category; else the listed ones
    /// (`logAll` means all). Err names an unknown category (nothing is changed then).
    pub fn set_debug_logging(&mut self, on: bool, names: &[String]) -> Result<(), String> {
        for n in names {
            if !self.categories.iter().any(|(c, _, _)| c == n) {
                return Err(format!("unknown log category '{n}'"));
            }
        }
        let all = names.is_empty() || names.iter().any(|n| n == "logAll");
        for (c, _, flag) in self.categories.iter_mut() {
            if all || names.contains(c) {
                *flag = on;
            }
        }
        Ok(())
    }

    /// Whether a message in `category` would be passed on: refusals (discard, error, fatal)
    /// always are, so that an importer that instantiates with `loggingOn` false still learns
    /// why a call was refused; the rest when its category is switched on (switching `logAll`
    /// switches every category, so one switched off afterwards stays off).
    pub fn enabled(&self, status: Status, category: &str) -> bool {
        if matches!(status, Status::Discard | Status::Error | Status::Fatal) {
            return true;
        }
        self.categories
            .iter()
            .any(|(c, _, on)| *on && c == category)
    }

    /// Whether the importer gave a logger callback.
    pub fn has_callback(&self) -> bool {
        self.callback.is_some()
    }

    /// Logs `message` with the category of `status`.
    pub fn log(&self, status: Status, message: &str) {
        self.log_in(status, category_for(status), message);
    }

    /// Logs `message` under `category` (a declared category; falls back to the status's).
    pub fn log_in(&self, status: Status, category: &str, message: &str) {
        let Some(cb) = self.callback else { return };
        if !self.enabled(status, category) {
            return;
        }
        if let Some(held) = self.deferred.borrow_mut().as_mut() {
            held.push((status, category.to_string(), message.to_string()));
            return;
        }
        let cat = self
            .categories
            .iter()
            .find(|(c, _, _)| c == category)
            .or_else(|| {
                let fallback = category_for(status);
                self.categories.iter().find(|(c, _, _)| c == fallback)
            })
            .map(|(_, cs, _)| cs.as_ptr())
            .unwrap_or(c"logAll".as_ptr());
        let msg = c_string(&escape_percent(message));
        // SAFETY: the importer's callback with valid NUL-terminated strings that outlive the
        // call, and the environment pointer it gave us.
        unsafe {
            cb(
                self.environment,
                self.instance_name.as_ptr(),
                status as c_int,
                cat,
                msg.as_ptr() as *const c_char,
            )
        };
    }
}

/// What a model sees of the importer's logger during a call: messages under the model's own
/// log categories (those it declares with [`crate::DescriptionBuilder::log_category`]), passed
/// on with status fmi2OK when `fmi2SetDebugLogging` (or `loggingOn` at instantiation) has the
/// category on. Ask [`ModelLog::enabled`] before formatting an expensive message.
#[derive(Clone, Copy)]
pub struct ModelLog<'a> {
    logger: Option<&'a Logger>,
}

impl<'a> ModelLog<'a> {
    /// A log that drops everything (a call made outside the FMI layer, such as a unit test's).
    pub const NONE: ModelLog<'static> = ModelLog { logger: None };

    /// The log of an instance's logger.
    pub fn new(logger: &'a Logger) -> Self {
        ModelLog {
            logger: Some(logger),
        }
    }

    /// Whether a message under `category` would reach the importer: there is a logger callback
    /// and the category (or `logAll`) is on.
    pub fn enabled(&self, category: &str) -> bool {
        self.logger
            .is_some_and(|l| l.has_callback() && l.enabled(Status::Ok, category))
    }

    /// Logs `message` under `category` (dropped unless [`ModelLog::enabled`]).
    pub fn log(&self, category: &str, message: &str) {
        if let Some(l) = self.logger {
            l.log_in(Status::Ok, category, message);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With logging off and every category switched off, a refusal's reason is still passed
    /// on; a warning or an event is not.
    #[test]
    fn refusals_are_logged_whatever_the_categories() {
        let names = [
            "logEvents",
            "logStatusWarning",
            "logStatusDiscard",
            "logStatusError",
            "logStatusFatal",
        ];
        let mut l = Logger::new(None, std::ptr::null_mut(), "i", false, &names);
        l.set_debug_logging(false, &[]).unwrap();
        for s in [Status::Discard, Status::Error, Status::Fatal] {
            assert!(l.enabled(s, category_for(s)), "{s:?}");
        }
        assert!(!l.enabled(Status::Warning, "logStatusWarning"));
        assert!(!l.enabled(Status::Ok, "logEvents"));
    }
}
