//! Network arithmetic (stub: being built).
