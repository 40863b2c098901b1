//! The GPU front end: WGSL compute shaders through wgpu, bit-exact with the CPU reference.
