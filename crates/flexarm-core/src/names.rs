//! Names of the scenario's kinds: one list per enum, from which its names, its
//! parsing and the values a scenario accepts all come.
//!
//! Every enum a scenario file names by a string (`controller.kind`,
//! `surface.shape`, `surface.side`, `contact.model`, `controller.lambda_form`,
//! `controller.elbow`, `arm.link2.boundary`, `sim.integrator`) implements
//! [`Named`]: its values in the order messages list them, and each value's name.
//! Its `Deserialize` reads a name and refuses any other string with
//! `must be one of "a", "b", found "x"`, raised inside the value's deserializer
//! so that the scenario's error carries the value's line and column; its
//! `Serialize` writes the name.

use serde::de::{self, Visitor};
use std::fmt;
use std::marker::PhantomData;

/// An enum whose values have names (the scenario files' spelling).
pub trait Named: Copy + PartialEq + Sized + 'static {
    /// Every value, in the order messages list them.
    const ALL: &'static [Self];

    /// The value's name.
    fn name(self) -> &'static str;

    /// The value of `name` (exact spelling), if any.
    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| v.name() == name)
    }

    /// The names, quoted and comma-separated: `"a", "b", "c"`.
    fn quoted_names() -> String {
        Self::ALL.iter().map(|v| format!("\"{}\"", v.name())).collect::<Vec<_>>().join(", ")
    }

    /// The message for a name that is none of these: `must be one of "a", "b", found "x"`.
    fn refusal(found: &str) -> String {
        format!("must be one of {}, found \"{found}\"", Self::quoted_names())
    }
}

/// Reads a [`Named`] value from a string (the `Deserialize` of every named enum).
pub fn deserialize_named<'de, D: de::Deserializer<'de>, T: Named>(d: D) -> Result<T, D::Error> {
    struct NameVisitor<T>(PhantomData<T>);
    impl<T: Named> Visitor<'_> for NameVisitor<T> {
        type Value = T;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            // As a `String` field says it: the message of a number given for a name.
            f.write_str("a string")
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<T, E> {
            T::from_name(v).ok_or_else(|| E::custom(T::refusal(v)))
        }
    }
    d.deserialize_str(NameVisitor(PhantomData))
}

/// `Serialize` (the name) and `Deserialize` (from the name, [`deserialize_named`])
/// for a type that implements [`Named`].
macro_rules! serde_by_name {
    ($t:ty) => {
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str($crate::names::Named::name(*self))
            }
        }
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                $crate::names::deserialize_named(d)
            }
        }
    };
}
pub(crate) use serde_by_name;

/// Defines an enum of named values: `Variant = "name"` per value, in the order
/// messages list them. It gets [`Named`], an inherent `name`, `Display` (the
/// name) and the serde impls of [`serde_by_name`]. A value that exists only with a
/// cargo feature is written `@cfg(feature = "...") Variant = "name"` after its
/// doc comment.
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $($(#[$vmeta:meta])* $(@cfg($cfg:meta))? $variant:ident = $text:literal,)+
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        $vis enum $name {
            $($(#[$vmeta])* $(#[cfg($cfg)])? $variant,)+
        }

        impl $name {
            /// The value's name, as scenario files write it.
            pub const fn name(self) -> &'static str {
                match self {
                    $($(#[cfg($cfg)])? Self::$variant => $text,)+
                }
            }
        }

        impl $crate::names::Named for $name {
            const ALL: &'static [Self] = &[$($(#[cfg($cfg)])? Self::$variant,)+];
            fn name(self) -> &'static str {
                $name::name(self)
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        $crate::names::serde_by_name!($name);
    };
}
pub(crate) use named_enum;

// The enums of other stages that scenario files name.

impl Named for crate::constraint::Side {
    const ALL: &'static [Self] = &[Self::Outside, Self::Inside];
    fn name(self) -> &'static str {
        match self {
            Self::Outside => "outside",
            Self::Inside => "inside",
        }
    }
}
serde_by_name!(crate::constraint::Side);

impl Named for crate::beam::Boundary {
    const ALL: &'static [Self] = &[Self::ClampedMass, Self::ClampedFree];
    fn name(self) -> &'static str {
        crate::beam::Boundary::name(self)
    }
}
serde_by_name!(crate::beam::Boundary);

/// The integrators in [`IntegratorKind::ALL`](crate::integrate::IntegratorKind::ALL)'s
/// order, by their stable names: the one list of the integrators a scenario may
/// name (`sim.integrator`).
impl Named for crate::integrate::IntegratorKind {
    const ALL: &'static [Self] = &crate::integrate::IntegratorKind::ALL;
    fn name(self) -> &'static str {
        crate::integrate::IntegratorKind::name(self)
    }
}
serde_by_name!(crate::integrate::IntegratorKind);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraint::Side;
    use crate::integrate::IntegratorKind;

    named_enum! {
        /// A test enum.
        enum Colour {
            /// Red.
            Red = "red",
            /// Dark blue.
            DarkBlue = "dark-blue",
        }
    }

    #[derive(Debug, serde::Deserialize, serde::Serialize)]
    struct Doc {
        colour: Colour,
        side: Side,
    }

    #[test]
    fn names_round_trip_and_a_wrong_name_lists_the_valid_ones() {
        let d: Doc = toml::from_str("colour = \"dark-blue\"\nside = \"inside\"\n").unwrap();
        assert_eq!((d.colour, d.side), (Colour::DarkBlue, Side::Inside));
        assert_eq!(toml::to_string(&d).unwrap(), "colour = \"dark-blue\"\nside = \"inside\"\n");
        let e = toml::from_str::<Doc>("colour = \"green\"\nside = \"inside\"\n").unwrap_err();
        assert_eq!(e.message(), "must be one of \"red\", \"dark-blue\", found \"green\"");
        // At the value: line 1, from its opening quote.
        assert_eq!(e.span(), Some(9..16));
        let e = toml::from_str::<Doc>("colour = 3\nside = \"inside\"\n").unwrap_err();
        assert_eq!(e.message(), "invalid type: integer `3`, expected a string");
        assert_eq!(Colour::DarkBlue.to_string(), "dark-blue");
        assert_eq!(Colour::from_name("Red"), None);
    }

    #[test]
    fn the_integrators_are_integrator_kinds_list() {
        let names: Vec<&str> = <IntegratorKind as Named>::ALL.iter().map(|k| Named::name(*k)).collect();
        assert_eq!(names, IntegratorKind::ALL.map(|k| k.name()));
        assert_eq!(<IntegratorKind as Named>::from_name("rk853"), Some(IntegratorKind::Rk853));
        // Exact names only (FromStr also takes method names and any case).
        assert_eq!(<IntegratorKind as Named>::from_name("RK45"), None);
    }
}
