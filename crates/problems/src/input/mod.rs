//! Reading problem files: the TOML document and its sections ([`file`](mod@file), [`optimize_file`]), the
//! validated problem ([`problem`]), plausible ranges ([`plausible`]), memory estimates before any
//! allocation ([`memory`]), one-line errors naming the key ([`error`]), the files `finopt init`
//! writes ([`template`]) and the provenance of outputs ([`provenance`]).

pub mod error;
pub mod file;
pub mod memory;
pub mod optimize_file;
pub mod plausible;
pub mod problem;
pub mod provenance;
pub mod template;
