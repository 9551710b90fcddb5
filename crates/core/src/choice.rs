//! The case file's string-valued choices (`solver_method`, `rail_model`, `support`,
//! `vehicle_model`, `flat_shape`): one macro writes each one's names, parser and printer.

/// Implements `NAMES` (in the order given, which error messages print), `from_name` and `name`
/// for a choice enum, from one list of `Variant => "name"` pairs. `name` matches every variant, so
/// a variant left out of the list does not compile.
macro_rules! choice_names {
    ($t:ident { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $t {
            /// The names used in case files.
            pub const NAMES: [&'static str; [$($name),+].len()] = [$($name),+];

            /// Parses a case-file name.
            pub fn from_name(s: &str) -> Option<Self> {
                match s {
                    $($name => Some($t::$variant),)+
                    _ => None,
                }
            }

            /// The case-file name.
            pub fn name(&self) -> &'static str {
                match self {
                    $($t::$variant => $name,)+
                }
            }
        }
    };
}
pub(crate) use choice_names;
