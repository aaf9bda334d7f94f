//! The PushT task (stub: being built).
