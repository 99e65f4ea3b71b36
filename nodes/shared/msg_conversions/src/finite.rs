//! Non-finite floats anywhere in a message: [`first_non_finite`] walks any generated type through
//! `serde` (so it works for every message, service and action type) and names the field's path,
//! e.g. `pose.position.x` or `position[3]`.

use serde::ser::{self, Serialize};

use crate::InputError;

/// The path of the first non-finite float in `msg` (e.g. `pose.position.x`, `position[3]`)
/// and its value, or None if all are finite.
pub fn first_non_finite<M: Serialize>(msg: &M) -> Option<(String, f64)> {
    let mut finder = Finder { found: None };
    // Errors only stop the walk early; the path is gathered on the way back out, so a message
    // whose floats are all finite allocates nothing.
    let Err(Stop(mut path)) = msg.serialize(&mut finder) else { return None };
    let value = finder.found?;
    path.reverse();
    let mut s = String::new();
    for seg in &path {
        match seg {
            Seg::Field(f) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(f);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    Some((s, value))
}

/// `Ok` if every float in `msg` is finite, else [`InputError::NonFinite`] for the first one.
pub fn all_finite<M: Serialize>(msg: &M) -> Result<(), InputError> {
    match first_non_finite(msg) {
        Some((field, value)) => Err(InputError::NonFinite { field, value }),
        None => Ok(()),
    }
}

/// Stops the walk at the first non-finite float; carries the path to it, innermost first.
/// [`all_finite`] for a part of a message at path `prefix` (e.g. `pose.pose`): the error names the
/// field from the message's root.
pub fn all_finite_at<M: Serialize>(msg: &M, prefix: &str) -> Result<(), InputError> {
    match first_non_finite(msg) {
        Some((field, value)) => Err(InputError::NonFinite { field: format!("{prefix}.{field}"), value }),
        None => Ok(()),
    }
}

#[derive(Debug)]
struct Stop(Vec<Seg>);
impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("stop")
    }
}
impl std::error::Error for Stop {}
impl ser::Error for Stop {
    fn custom<T: std::fmt::Display>(_: T) -> Self {
        Stop(Vec::new())
    }
}

#[derive(Debug)]
enum Seg {
    Field(&'static str),
    Index(usize),
}

struct Finder {
    found: Option<f64>,
}

impl Finder {
    fn float(&mut self, v: f64) -> Result<(), Stop> {
        if v.is_finite() {
            return Ok(());
        }
        self.found = Some(v);
        Err(Stop(Vec::new()))
    }
}

macro_rules! ignore {
    ($($f:ident: $t:ty),*) => { $(fn $f(self, _: $t) -> Result<(), Stop> { Ok(()) })* };
}

impl<'a> ser::Serializer for &'a mut Finder {
    type Ok = ();
    type Error = Stop;
    type SerializeSeq = Items<'a>;
    type SerializeTuple = Items<'a>;
    type SerializeTupleStruct = Items<'a>;
    type SerializeTupleVariant = Items<'a>;
    type SerializeMap = Items<'a>;
    type SerializeStruct = Fields<'a>;
    type SerializeStructVariant = Fields<'a>;

    ignore!(serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32, serialize_i64: i64,
            serialize_u8: u8, serialize_u16: u16, serialize_u32: u32, serialize_u64: u64, serialize_char: char,
            serialize_str: &str, serialize_bytes: &[u8]);
    fn serialize_f32(self, v: f32) -> Result<(), Stop> {
        self.float(v as f64)
    }
    fn serialize_f64(self, v: f64) -> Result<(), Stop> {
        self.float(v)
    }
    fn serialize_none(self) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_some<T: ?Sized + Serialize>(self, v: &T) -> Result<(), Stop> {
        v.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_newtype_struct<T: ?Sized + Serialize>(self, _: &'static str, v: &T) -> Result<(), Stop> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        v: &T,
    ) -> Result<(), Stop> {
        v.serialize(self)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Items<'a>, Stop> {
        Ok(Items { f: self, i: 0 })
    }
    fn serialize_tuple(self, _: usize) -> Result<Items<'a>, Stop> {
        Ok(Items { f: self, i: 0 })
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Items<'a>, Stop> {
        Ok(Items { f: self, i: 0 })
    }
    fn serialize_tuple_variant(self, _: &'static str, _: u32, _: &'static str, _: usize) -> Result<Items<'a>, Stop> {
        Ok(Items { f: self, i: 0 })
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Items<'a>, Stop> {
        Ok(Items { f: self, i: 0 })
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Fields<'a>, Stop> {
        Ok(Fields { f: self })
    }
    fn serialize_struct_variant(self, _: &'static str, _: u32, _: &'static str, _: usize) -> Result<Fields<'a>, Stop> {
        Ok(Fields { f: self })
    }
}

struct Items<'a> {
    f: &'a mut Finder,
    i: usize,
}

impl Items<'_> {
    fn item<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Stop> {
        let i = self.i;
        self.i += 1;
        v.serialize(&mut *self.f).map_err(|Stop(mut path)| {
            path.push(Seg::Index(i));
            Stop(path)
        })
    }
}

macro_rules! items {
    ($($tr:ident :: $m:ident),*) => {$(
        impl ser::$tr for Items<'_> {
            type Ok = ();
            type Error = Stop;
            fn $m<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Stop> { self.item(v) }
            fn end(self) -> Result<(), Stop> { Ok(()) }
        }
    )*};
}
items!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field
);

impl ser::SerializeMap for Items<'_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_key<T: ?Sized + Serialize>(&mut self, _: &T) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_value<T: ?Sized + Serialize>(&mut self, v: &T) -> Result<(), Stop> {
        self.item(v)
    }
    fn end(self) -> Result<(), Stop> {
        Ok(())
    }
}

struct Fields<'a> {
    f: &'a mut Finder,
}

impl Fields<'_> {
    fn field<T: ?Sized + Serialize>(&mut self, name: &'static str, v: &T) -> Result<(), Stop> {
        v.serialize(&mut *self.f).map_err(|Stop(mut path)| {
            path.push(Seg::Field(name));
            Stop(path)
        })
    }
}

macro_rules! fields {
    ($($tr:ident),*) => {$(
        impl ser::$tr for Fields<'_> {
            type Ok = ();
            type Error = Stop;
            fn serialize_field<T: ?Sized + Serialize>(&mut self, name: &'static str, v: &T) -> Result<(), Stop> { self.field(name, v) }
            fn end(self) -> Result<(), Stop> { Ok(()) }
        }
    )*};
}
fields!(SerializeStruct, SerializeStructVariant);

#[cfg(test)]
mod tests {
    use super::*;
    use epc_msgs::geometry_msgs::msg::PoseStamped;
    use epc_msgs::sensor_msgs::msg::JointState;

    #[test]
    fn finds_the_path_of_a_nan_in_a_nested_message() {
        let mut pose = PoseStamped::default();
        assert_eq!(first_non_finite(&pose), None);
        pose.pose.orientation.z = f64::NAN;
        let (path, v) = first_non_finite(&pose).unwrap();
        assert_eq!(path, "pose.orientation.z");
        assert!(v.is_nan());
    }

    #[test]
    fn finds_infinities_in_arrays_with_their_index() {
        let js = JointState { position: vec![0.0, 1.0, f64::INFINITY], ..Default::default() };
        assert_eq!(first_non_finite(&js), Some(("position[2]".to_string(), f64::INFINITY)));
        let cov = epc_msgs::geometry_msgs::msg::PoseWithCovariance {
            covariance: std::array::from_fn(|i| if i == 35 { f64::NEG_INFINITY } else { 0.0 }),
            ..Default::default()
        };
        assert_eq!(first_non_finite(&cov).unwrap().0, "covariance[35]");
    }
}
