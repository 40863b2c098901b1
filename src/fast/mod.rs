//! The fast CPU front end: bit-exact with the reference, for high-frame-rate pipelines.
