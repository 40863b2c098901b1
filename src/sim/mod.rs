//! The closed-loop simulator: scenarios, renderer and the servo loop.
