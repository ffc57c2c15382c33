//! Shared by the CPU-only shader tests of `krossa-contact`, `krossa-fracture` and
//! `krossa-dem` (included with `#[path]`): a WGSL source parsed and validated by naga,
//! then asked for its struct sizes and function names.
#![allow(dead_code)]

/// A shader that parsed and validated, with its layout.
pub struct Checked {
    /// The naga module.
    pub module: naga::Module,
    layouter: naga::proc::Layouter,
}

/// Parses and validates `src` with `caps` (panics naming `what` otherwise).
pub fn validated(src: &str, caps: naga::valid::Capabilities, what: &str) -> Checked {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{what} parses: {}", e.emit_to_string(src)));
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps)
        .validate(&module)
        .unwrap_or_else(|e| panic!("{what} validates: {e:?}"));
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    Checked { module, layouter }
}

impl Checked {
    /// The byte size of struct `name` (panics if there is none).
    pub fn struct_size(&self, name: &str) -> usize {
        let (handle, _) = self
            .module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("struct {name}"));
        self.layouter[handle].size as usize
    }

    /// Whether the module defines function `name`.
    pub fn has_function(&self, name: &str) -> bool {
        self.module
            .functions
            .iter()
            .any(|(_, f)| f.name.as_deref() == Some(name))
    }
}
