//! Shared by `tests/cdr.rs` and `examples/cdr_dump.rs`: fixed sample values of every
//! message type and CDR helpers using the serializer RustDDS uses.

pub mod samples;
