//! Panics as one line of error, never a backtrace dump: a panic is a bug,
//! but it must not cost a batch its other files, nor print more than the
//! one `error:` line every failure gets.

use std::any::Any;
use std::cell::RefCell;

thread_local! {
    /// Where the last panic on this thread happened (`file:line`).
    static WHERE: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Replaces the default hook (which prints several lines) with one that
/// only records where the panic happened, for [`message`].
pub(crate) fn install_hook() {
    std::panic::set_hook(Box::new(|info| {
        let at = info.location().map(|l| format!("{}:{}", l.file(), l.line()));
        WHERE.with(|w| *w.borrow_mut() = at);
    }));
}

/// The panic's message and where it happened.
pub(crate) fn message(payload: &Box<dyn Any + Send>) -> String {
    let text = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".to_string());
    match WHERE.with(|w| w.borrow_mut().take()) {
        Some(at) => format!("{text} (at {at})"),
        None => text,
    }
}
