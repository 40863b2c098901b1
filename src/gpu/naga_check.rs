//! Every WGSL shader parses and validates with naga (no GPU needed); the `Params` struct each
//! gets from `shaders/params.wgsl` matches `gpu::Params` field for field, `struct Step` of
//! `shaders/step.wgsl` (in `morph.wgsl` and the generated sweeps) matches `gpu::params::Step`,
//! and the shared constants have the values of `gpu::params::CONSTANTS`.

use crate::gpu;

const SHADERS: [(&str, &str); 7] = [
    ("layout.wgsl", gpu::layout::SOURCE),
    ("morph.wgsl", gpu::morph::SOURCE),
    ("gain.wgsl", gpu::gain::SOURCE),
    ("histogram.wgsl", gpu::histogram::SOURCE),
    ("otsu.wgsl", gpu::otsu::SOURCE),
    ("binarize.wgsl", gpu::binarize::SOURCE),
    ("moments.wgsl", gpu::moments::SOURCE),
];

fn parse(name: &str, source: &str) -> naga::Module {
    naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)))
}

#[test]
fn every_shader_validates() {
    for (name, source) in SHADERS {
        let module = parse(name, source);
        // Validate for the portable subset: no 64-bit integers, no optional capabilities.
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        );
        validator
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        assert!(!module.entry_points.is_empty(), "{name} has no entry point");
    }
}

/// Checks that `module` declares struct `ty_name` with `fields`, packed 32-bit scalars.
fn check_struct(name: &str, module: &naga::Module, ty_name: &str, fields: &[&str], size: usize) {
    let (_, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(ty_name))
        .unwrap_or_else(|| panic!("{name} declares no {ty_name}"));
    let naga::TypeInner::Struct { members, span } = &ty.inner else {
        panic!("{name}: {ty_name} is not a struct");
    };
    let names: Vec<&str> = members.iter().filter_map(|m| m.name.as_deref()).collect();
    assert_eq!(names, fields, "{name}: {ty_name} fields");
    for (i, m) in members.iter().enumerate() {
        assert_eq!(m.offset, 4 * i as u32, "{name}: offset of {:?}", m.name);
        let inner = &module.types[m.ty].inner;
        let scalar = |t: &naga::TypeInner| {
            *t == naga::TypeInner::Scalar(naga::Scalar::U32)
                || *t == naga::TypeInner::Scalar(naga::Scalar::I32)
        };
        match inner {
            // `Step::off`: 8 vec4<i32> at a 16-byte stride, packed like `[[i32; 4]; 8]`.
            naga::TypeInner::Array { base, size, stride } => {
                assert_eq!(*stride, 16, "{name}: {:?} stride", m.name);
                assert_eq!(
                    *size,
                    naga::ArraySize::Constant(std::num::NonZeroU32::new(8).unwrap()),
                    "{name}: {:?} length",
                    m.name
                );
                assert_eq!(
                    module.types[*base].inner,
                    naga::TypeInner::Vector {
                        size: naga::VectorSize::Quad,
                        scalar: naga::Scalar::I32
                    },
                    "{name}: {:?} element",
                    m.name
                );
            }
            t => assert!(scalar(t), "{name}: {:?} is not a 32-bit integer", m.name),
        }
    }
    assert_eq!(*span as usize, size, "{name}: {ty_name} size");
}

#[test]
fn params_struct_matches_rust() {
    for (name, source) in SHADERS {
        let module = parse(name, source);
        let size = std::mem::size_of::<gpu::GpuParams>();
        check_struct(name, &module, "Params", &gpu::GpuParams::FIELDS, size);
    }
}

#[test]
fn step_struct_matches_rust() {
    let module = parse("morph.wgsl", gpu::morph::SOURCE);
    let size = std::mem::size_of::<gpu::params::Step>();
    check_struct(
        "morph.wgsl",
        &module,
        "Step",
        &gpu::params::Step::FIELDS,
        size,
    );
}

/// The value of a named `const` of a module, if it declares one.
fn constant(module: &naga::Module, wanted: &str) -> Option<u32> {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(wanted))?;
    match module.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::U32(v)) => Some(v),
        ref e => panic!("{wanted} is not a u32 literal: {e:?}"),
    }
}

/// Every shared constant has the Rust value in every shader that declares it, and each is
/// declared by at least one shader.
#[test]
fn shader_constants_match_rust() {
    let modules: Vec<(&str, naga::Module)> =
        SHADERS.iter().map(|(n, s)| (*n, parse(n, s))).collect();
    for (wanted, value) in gpu::params::CONSTANTS {
        let mut found = 0;
        for (name, module) in &modules {
            if let Some(v) = constant(module, wanted) {
                assert_eq!(v, value, "{name}: {wanted}");
                found += 1;
            }
        }
        assert!(found > 0, "no shader declares {wanted}");
    }
    // The workgroup sizes the dispatches assume.
    let (_, moments) = &modules[6];
    let ep = &moments.entry_points[0];
    assert_eq!(ep.workgroup_size, [gpu::moments::GROUP_TILES, 1, 1]);
    let (_, morph) = &modules[1];
    for ep in &morph.entry_points {
        let (x, y) = if ep.name == "chords" {
            (16, 16)
        } else {
            gpu::morph::GROUP_RUNS
        };
        assert_eq!(ep.workgroup_size, [x, y, 1], "morph.wgsl {}", ep.name);
    }
}

/// The generated sweep shaders (`gpu::sweep::source`) of every radius, in both shapes: they
/// validate, declare `Step` as `gpu::params::Step` and the workgroup size the dispatches
/// assume, and use 32-bit integers only.
#[test]
fn every_generated_sweep_validates() {
    use gpu::sweep::{MAX_RADIUS, Shape};
    let size = std::mem::size_of::<gpu::params::Step>();
    for r in 1..=MAX_RADIUS {
        for cpu in [true, false] {
            let shape = Shape::new(r, cpu).expect("a sweep radius");
            let name = format!("sweep r = {r}, run {}", shape.run);
            let source = gpu::sweep::source(&shape);
            let module = parse(&name, &source);
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::empty(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&source)));
            check_struct(&name, &module, "Step", &gpu::params::Step::FIELDS, size);
            assert_eq!(module.entry_points.len(), 1, "{name}");
            assert_eq!(
                module.entry_points[0].workgroup_size,
                [shape.group, 1, 1],
                "{name}"
            );
            assert_32_bit(&name, &module);
        }
    }
}

fn assert_32_bit(name: &str, module: &naga::Module) {
    for (_, ty) in module.types.iter() {
        if let naga::TypeInner::Scalar(s) | naga::TypeInner::Vector { scalar: s, .. } = ty.inner {
            assert!(s.width <= 4, "{name}: 64-bit type {:?}", ty.name);
        }
    }
}

#[test]
fn shaders_use_32_bit_integers_only() {
    for (name, source) in SHADERS {
        assert_32_bit(name, &parse(name, source));
    }
}
