//! Every WGSL shader parses and validates with naga (no GPU needed), and the `Params` struct it
//! gets from `shaders/params.wgsl` matches `ibvs::gpu::Params` field for field.

use ibvs::gpu;

const SHADERS: [(&str, &str); 6] = [
    ("layout.wgsl", gpu::layout::SOURCE),
    ("morph.wgsl", gpu::morph::SOURCE),
    ("gain.wgsl", gpu::gain::SOURCE),
    ("histogram.wgsl", gpu::histogram::SOURCE),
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

#[test]
fn params_struct_matches_rust() {
    let size = std::mem::size_of::<gpu::Params>() as u32;
    for (name, source) in SHADERS {
        let module = parse(name, source);
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some("Params"))
            .unwrap_or_else(|| panic!("{name} declares no Params"));
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{name}: Params is not a struct");
        };
        let names: Vec<&str> = members.iter().filter_map(|m| m.name.as_deref()).collect();
        assert_eq!(names, gpu::Params::FIELDS, "{name}: Params fields");
        for (i, m) in members.iter().enumerate() {
            assert_eq!(m.offset, 4 * i as u32, "{name}: offset of {:?}", m.name);
            let inner = &module.types[m.ty].inner;
            assert_eq!(
                *inner,
                naga::TypeInner::Scalar(naga::Scalar::U32),
                "{name}: {:?} is not u32",
                m.name
            );
        }
        assert_eq!(*span, size, "{name}: Params size");
    }
}

#[test]
fn shaders_use_32_bit_integers_only() {
    for (name, source) in SHADERS {
        let module = parse(name, source);
        for (_, ty) in module.types.iter() {
            if let naga::TypeInner::Scalar(s) | naga::TypeInner::Vector { scalar: s, .. } = ty.inner
            {
                assert!(s.width <= 4, "{name}: 64-bit type {:?}", ty.name);
            }
        }
    }
}
