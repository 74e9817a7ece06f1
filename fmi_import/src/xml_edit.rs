//! Changing one attribute of chosen elements in an XML text while keeping everything else as it was: what
//! `best.fmu` does to its `modelDescription.xml` (the `start` of the optimized parameters) and `best.ssp` to
//! its `.ssv` files (the `value` of the parameters it sets).

use quick_xml::events::{BytesStart, Event};

use xml_bounds::line_column;

/// Where a rewrite failed: the byte offset in the text and quick-xml's message.
pub(crate) struct XmlEditError {
    pub offset: usize,
    pub message: String,
}

impl XmlEditError {
    /// 1-based (line, column) of the failure in `text`.
    pub fn line_column(&self, text: &str) -> (usize, usize) {
        line_column(text, self.offset)
    }
}

/// The elements that carry a variable's typed value, in FMI 2.0 model descriptions and SSP 1.0 parameter
/// sets alike.
pub(crate) const VALUE_ELEMENTS: &[&[u8]] =
    &[b"Real", b"Integer", b"Enumeration", b"Boolean", b"String"];

/// What to change: in every element whose local name is `owner` and whose `name` attribute `new_value`
/// maps to a value, the attribute `attribute` of each child element whose local name is in `children`.
pub(crate) struct AttributeEdit<'a> {
    /// The local name of the element that names the variable (`ScalarVariable`, `Parameter`).
    pub owner: &'a [u8],
    /// The local names of the child elements that carry the value.
    pub children: &'a [&'a [u8]],
    /// The attribute replaced on those children (`start`, `value`).
    pub attribute: &'a str,
    /// The new value text of a variable, by the owner's `name`; `None` leaves it alone.
    pub new_value: &'a dyn Fn(&str) -> Option<&'a str>,
}

/// The local name of an element (after any `prefix:`).
fn local(name: &[u8]) -> &[u8] {
    &name[name.iter().rposition(|&b| b == b':').map_or(0, |p| p + 1)..]
}

/// Re-emits `text` event by event with the edit applied; every other event is written back unchanged.
pub(crate) fn edit_attribute<'a>(
    text: &str,
    edit: &AttributeEdit<'a>,
) -> Result<String, XmlEditError> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut writer = quick_xml::Writer::new(Vec::with_capacity(text.len() + 64));
    // The new value of the owner element we are inside, if it has one.
    let mut value: Option<&'a str> = None;
    let fail = |reader: &quick_xml::Reader<&[u8]>, message: String| XmlEditError {
        offset: reader.error_position() as usize,
        message,
    };
    loop {
        let event = reader
            .read_event()
            .map_err(|e| fail(&reader, e.to_string()))?;
        let event = match event {
            Event::Eof => break,
            Event::Start(e) if local(e.name().as_ref()) == edit.owner => {
                value = e
                    .try_get_attribute("name")
                    .ok()
                    .flatten()
                    .and_then(|a| a.unescape_value().ok())
                    .and_then(|n| (edit.new_value)(&n));
                Event::Start(e)
            }
            Event::End(e) => {
                if local(e.name().as_ref()) == edit.owner {
                    value = None;
                }
                Event::End(e)
            }
            Event::Start(e) => Event::Start(replace(e, value, edit)),
            Event::Empty(e) => Event::Empty(replace(e, value, edit)),
            other => other,
        };
        writer
            .write_event(event)
            .map_err(|e| fail(&reader, e.to_string()))?;
    }
    String::from_utf8(writer.into_inner()).map_err(|e| XmlEditError {
        offset: text.len(),
        message: e.to_string(),
    })
}

/// `e` with `edit.attribute` set to `value` if it is a value-carrying child inside an owner being edited.
fn replace<'e>(e: BytesStart<'e>, value: Option<&str>, edit: &AttributeEdit) -> BytesStart<'e> {
    let Some(value) = value else { return e };
    if !edit.children.contains(&local(e.name().as_ref())) {
        return e;
    }
    let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
    let mut out = BytesStart::new(name);
    for a in e.attributes().flatten() {
        if a.key.as_ref() == edit.attribute.as_bytes() {
            out.push_attribute((edit.attribute, value));
        } else {
            out.push_attribute(a);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_named_owners_children_change_and_prefixes_are_kept() {
        let xml = r#"<?xml version="1.0"?>
<ssv:ParameterSet xmlns:ssv="x"><ssv:Parameters>
  <ssv:Parameter name="a"><ssv:Real value="1" unit="m"/></ssv:Parameter>
  <ssv:Parameter name="b"><ssv:Real value="2"/></ssv:Parameter>
  <!-- a comment --><ssv:Other value="3"/>
</ssv:Parameters></ssv:ParameterSet>"#;
        let out = edit_attribute(
            xml,
            &AttributeEdit {
                owner: b"Parameter",
                children: &[b"Real"],
                attribute: "value",
                new_value: &|n| (n == "a").then_some("7.5"),
            },
        )
        .ok()
        .unwrap();
        assert_eq!(
            out,
            xml.replace(r#"value="1" unit="m""#, r#"value="7.5" unit="m""#)
        );
    }

    #[test]
    fn malformed_xml_reports_where() {
        let e = edit_attribute(
            "<a><b></a>",
            &AttributeEdit {
                owner: b"a",
                children: VALUE_ELEMENTS,
                attribute: "v",
                new_value: &|_| None,
            },
        )
        .err()
        .unwrap();
        assert!(e.offset > 0 && e.offset <= 10, "{}", e.offset);
        assert!(!e.message.is_empty());
    }
}
