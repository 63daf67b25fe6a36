//! The report programs of the workspace (`src/bin/`), apart from the criterion benches: each
//! prints a table of docs/ with the command that makes it. Their math that users want (the
//! Bayes bound of data association) lives in the library crates, with tests.
#![deny(missing_docs)]
