//! Standard output that never panics: [`outln!`](crate::outln) writes a line, remembers the
//! first failure and skips the rest, and [`finish`] reports it. A closed pipe (`... | head -1`)
//! is a quiet success, as ripgrep does; any other failure (a full disk behind `> /dev/full`) is
//! exit status 2 with one line.

use std::cell::RefCell;
use std::io::{self, Write};

thread_local! {
    static FAILURE: RefCell<Option<io::Error>> = const { RefCell::new(None) };
}

/// Writes one line to stdout unless an earlier write failed.
pub fn write_line(args: std::fmt::Arguments<'_>) {
    FAILURE.with(|failure| {
        let mut failure = failure.borrow_mut();
        if failure.is_some() {
            return;
        }
        let mut out = io::stdout().lock();
        if let Err(e) = out.write_fmt(args).and_then(|()| out.write_all(b"\n")) {
            *failure = Some(e);
        }
    });
}

/// Flushes stdout; the first failure of the run, if any.
///
/// # Errors
/// The first write or flush error on stdout.
pub fn finish() -> io::Result<()> {
    let flushed = io::stdout().lock().flush();
    match FAILURE.with(|f| f.borrow_mut().take()) {
        Some(e) => Err(e),
        None => flushed,
    }
}

/// `println!` that cannot panic: see [`write_line`].
#[macro_export]
macro_rules! outln {
    () => {
        $crate::output::write_line(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::output::write_line(format_args!($($arg)*))
    };
}
