//! Signal Temporal Logic.
