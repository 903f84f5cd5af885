//! The last guard before a report is printed: every number in it is
//! finite. serde_json writes NaN and infinity as `null` without a word, and
//! text formats them as `NaN`; a report that holds one is refused with the
//! member's path instead (a bug, since the readers and the analysis keep
//! every value finite).
//!
//! The walk allocates nothing until it finds a number: its path is kept as
//! static names and indices and written out only for the one it reports, so
//! a check of per-sample arrays costs a few instructions a number.

use serde::ser::{self, Serialize};

/// Where the first non-finite number is, as a path of members and indices
/// (`fit.errors.squareness_um_per_m`), if there is one.
pub(crate) fn first_non_finite<T: Serialize + ?Sized>(value: &T) -> Option<String> {
    let mut c = Checker { path: Vec::new(), found: None };
    let _ = value.serialize(&mut c);
    c.found
}

/// One step of a path: a struct's member or an enum's variant, a
/// sequence's index, or a map's key (named by its position only).
#[derive(Clone, Copy)]
enum Step {
    Name(&'static str),
    Index(usize),
    Key,
}

impl std::fmt::Display for Step {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Step::Name(n) => f.write_str(n),
            Step::Index(i) => write!(f, "{i}"),
            Step::Key => f.write_str("[key]"),
        }
    }
}

struct Checker {
    path: Vec<Step>,
    found: Option<String>,
}

/// Ends the walk at the first non-finite number.
#[derive(Debug)]
struct Found;

impl std::fmt::Display for Found {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a non-finite number")
    }
}

impl std::error::Error for Found {}

impl ser::Error for Found {
    fn custom<T: std::fmt::Display>(_: T) -> Found {
        Found
    }
}

impl Checker {
    fn float(&mut self, v: f64) -> Result<(), Found> {
        if v.is_finite() {
            return Ok(());
        }
        self.found = Some(if self.path.is_empty() {
            "(the value)".into()
        } else {
            self.path.iter().map(Step::to_string).collect::<Vec<_>>().join(".")
        });
        Err(Found)
    }

    fn at<T: Serialize + ?Sized>(&mut self, step: Step, value: &T) -> Result<(), Found> {
        self.path.push(step);
        let r = value.serialize(&mut *self);
        self.path.pop();
        r
    }
}

macro_rules! plain {
    ($($name:ident: $t:ty),*) => {
        $(fn $name(self, _: $t) -> Result<(), Found> { Ok(()) })*
    };
}

impl<'a> ser::Serializer for &'a mut Checker {
    type Ok = ();
    type Error = Found;
    type SerializeSeq = Seq<'a>;
    type SerializeTuple = Seq<'a>;
    type SerializeTupleStruct = Seq<'a>;
    type SerializeTupleVariant = Seq<'a>;
    type SerializeMap = Map<'a>;
    type SerializeStruct = Map<'a>;
    type SerializeStructVariant = Map<'a>;

    plain!(serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32,
        serialize_i64: i64, serialize_u8: u8, serialize_u16: u16, serialize_u32: u32,
        serialize_u64: u64, serialize_char: char, serialize_str: &str, serialize_bytes: &[u8]);

    fn serialize_f32(self, v: f32) -> Result<(), Found> {
        self.float(f64::from(v))
    }
    fn serialize_f64(self, v: f64) -> Result<(), Found> {
        self.float(v)
    }
    fn serialize_none(self) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<(), Found> {
        v.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<(), Found> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        v: &T,
    ) -> Result<(), Found> {
        self.at(Step::Name(variant), v)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Seq<'a>, Found> {
        Ok(Seq { c: self, index: 0 })
    }
    fn serialize_tuple(self, _: usize) -> Result<Seq<'a>, Found> {
        Ok(Seq { c: self, index: 0 })
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Seq<'a>, Found> {
        Ok(Seq { c: self, index: 0 })
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Seq<'a>, Found> {
        Ok(Seq { c: self, index: 0 })
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Map<'a>, Found> {
        Ok(Map { c: self, key: None })
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Map<'a>, Found> {
        Ok(Map { c: self, key: None })
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Map<'a>, Found> {
        Ok(Map { c: self, key: None })
    }
}

/// A sequence's elements, each at its index.
struct Seq<'a> {
    c: &'a mut Checker,
    index: usize,
}

impl Seq<'_> {
    fn element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Found> {
        let i = self.index;
        self.index += 1;
        self.c.at(Step::Index(i), v)
    }
}

macro_rules! seq_like {
    ($($tr:ident :: $m:ident),*) => {$(
        impl ser::$tr for Seq<'_> {
            type Ok = ();
            type Error = Found;
            fn $m<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Found> {
                self.element(v)
            }
            fn end(self) -> Result<(), Found> {
                Ok(())
            }
        }
    )*};
}
seq_like!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field
);

/// A map's or a struct's members, each at its key.
struct Map<'a> {
    c: &'a mut Checker,
    key: Option<Step>,
}

impl ser::SerializeMap for Map<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), Found> {
        // The reports' maps are serde_json values, which hold no NaN; a
        // key is named by its position only.
        key.serialize(&mut *self.c)?;
        self.key = Some(Step::Key);
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Found> {
        let key = self.key.take().unwrap_or(Step::Key);
        self.c.at(key, v)
    }
    fn end(self) -> Result<(), Found> {
        Ok(())
    }
}

macro_rules! struct_like {
    ($($tr:ident),*) => {$(
        impl ser::$tr for Map<'_> {
            type Ok = ();
            type Error = Found;
            fn serialize_field<T: Serialize + ?Sized>(
                &mut self,
                key: &'static str,
                v: &T,
            ) -> Result<(), Found> {
                self.c.at(Step::Name(key), v)
            }
            fn end(self) -> Result<(), Found> {
                Ok(())
            }
        }
    )*};
}
struct_like!(SerializeStruct, SerializeStructVariant);

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Serialize)]
    struct Inner {
        a_um: f64,
        list: Vec<Option<f64>>,
    }

    #[derive(serde::Serialize)]
    struct Outer {
        name: String,
        inner: Inner,
    }

    #[test]
    fn the_path_of_the_first_non_finite_number_is_found() {
        let ok =
            Outer { name: "x".into(), inner: Inner { a_um: 1.0, list: vec![None, Some(2.0)] } };
        assert_eq!(first_non_finite(&ok), None);
        let bad = Outer {
            name: "x".into(),
            inner: Inner { a_um: 1.0, list: vec![None, Some(f64::NAN)] },
        };
        assert_eq!(first_non_finite(&bad).as_deref(), Some("inner.list.1"));
        let inf = Inner { a_um: f64::INFINITY, list: vec![] };
        assert_eq!(first_non_finite(&inf).as_deref(), Some("a_um"));
        let v = serde_json::json!({"runs": [{"x": 1.0}], "ok": true});
        assert_eq!(first_non_finite(&v), None);
    }

    #[derive(serde::Serialize)]
    enum Shape {
        Spike(f64),
    }

    #[test]
    fn map_values_and_variants_have_their_steps() {
        let m = std::collections::BTreeMap::from([("a", 1.0), ("b", f64::NEG_INFINITY)]);
        assert_eq!(first_non_finite(&vec![m]).as_deref(), Some("0.[key]"));
        assert_eq!(first_non_finite(&[Shape::Spike(f64::NAN)]).as_deref(), Some("0.Spike"));
        assert_eq!(first_non_finite(&f64::NAN).as_deref(), Some("(the value)"));
    }
}
