//! The `finopt` command-line tool.
fn main() {}
