//! The XML parsing core: a small element tree over quick-xml, with byte
//! offsets kept so that every later error can say where it is.
//!
//! The tree is built in one pass and holds no I/O. Entities are resolved
//! (the five predefined ones and character references); comments,
//! processing instructions and the declaration are skipped.
//!
//! The tree is bounded: elements nest at most [`MAX_DEPTH`] deep and a
//! document holds at most [`MAX_NODES`] elements and attributes, so that
//! neither the stack (recursive walks, the drop) nor the memory (about a
//! hundred bytes a node) grows with a hostile file. A `.b5r` file is six
//! levels deep and holds a few hundred nodes.

use quick_xml::Reader;
use quick_xml::errors::{Error as QxError, IllFormedError, SyntaxError};
use quick_xml::events::Event;

use crate::error::{Error, ErrorKind, Location};

/// The deepest nesting of elements accepted (the root is depth 1).
pub(crate) const MAX_DEPTH: usize = 64;

/// The most elements and attributes a document may hold, together.
pub(crate) const MAX_NODES: usize = 1_000_000;

/// One element of the tree.
#[derive(Debug, Clone)]
pub(crate) struct Element {
    pub name: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Element>,
    /// Concatenated character data, entities resolved, not trimmed.
    pub text: String,
    /// Byte offset of the element's `<`.
    pub start: usize,
    /// Byte offset of the first character of its text (or of the element).
    pub text_start: usize,
}

impl Element {
    fn new(name: String, attrs: Vec<(String, String)>, start: usize) -> Element {
        Element { name, attrs, children: Vec::new(), text: String::new(), start, text_start: start }
    }

    /// The first child with this name.
    pub fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    /// All children with this name.
    pub fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    /// An attribute's value.
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }
}

impl Drop for Element {
    /// Children are dropped from a work list, not by recursion, so the
    /// stack does not depend on the depth.
    fn drop(&mut self) {
        let mut pending = std::mem::take(&mut self.children);
        while let Some(mut el) = pending.pop() {
            pending.append(&mut el.children);
        }
    }
}

fn qx_error(doc: &str, pos: u64, e: QxError, open: Option<&str>) -> Error {
    let loc = Location::at_byte(doc, pos as usize);
    let kind = match &e {
        QxError::Syntax(
            SyntaxError::UnclosedTag
            | SyntaxError::UnclosedCData
            | SyntaxError::UnclosedComment
            | SyntaxError::UnclosedPI
            | SyntaxError::UnclosedXmlDecl
            | SyntaxError::UnclosedDoctype
            | SyntaxError::UnclosedSingleQuotedAttributeValue
            | SyntaxError::UnclosedDoubleQuotedAttributeValue,
        )
        | QxError::IllFormed(IllFormedError::UnclosedReference)
            if !doc.as_bytes().get(pos as usize..).is_some_and(|rest| rest.contains(&b'>')) =>
        {
            ErrorKind::Truncated { element: open.unwrap_or("TEST_DOCUMENT").to_string() }
        }
        QxError::IllFormed(IllFormedError::MissingEndTag(name)) => {
            ErrorKind::Truncated { element: name.clone() }
        }
        _ => ErrorKind::NotXml { message: e.to_string() },
    };
    Error::new(kind).with_location(loc)
}

fn not_xml(doc: &str, pos: usize, message: &str) -> Error {
    Error::new(ErrorKind::NotXml { message: message.to_string() })
        .with_location(Location::at_byte(doc, pos))
}

/// Parses a whole document into its root element.
///
/// # Errors
/// [`ErrorKind::Empty`], [`ErrorKind::NotXml`] or [`ErrorKind::Truncated`],
/// with the line and column where the parser stopped.
pub(crate) fn parse(doc: &str) -> Result<Element, Error> {
    if doc.trim().is_empty() {
        return Err(Error::new(ErrorKind::Empty));
    }
    let mut reader = Reader::from_str(doc);
    reader.config_mut().check_end_names = true;
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;
    let mut nodes = 0usize;
    loop {
        let before = reader.buffer_position() as usize;
        let event = match reader.read_event() {
            Ok(ev) => ev,
            Err(e) => {
                let open = stack.last().map(|el| el.name.as_str());
                return Err(qx_error(doc, reader.error_position(), e, open));
            }
        };
        match event {
            Event::Start(s) => {
                let el = element_from(doc, &s, before, &stack, &root)?;
                count(doc, before, &mut nodes, &el, stack.len() + 1)?;
                stack.push(el);
            }
            Event::Empty(s) => {
                let el = element_from(doc, &s, before, &stack, &root)?;
                count(doc, before, &mut nodes, &el, stack.len() + 1)?;
                attach(&mut stack, &mut root, el);
            }
            Event::End(_) => {
                // check_end_names guarantees a matching open element.
                let Some(el) = stack.pop() else {
                    return Err(not_xml(doc, before, "an end tag without a start tag"));
                };
                attach(&mut stack, &mut root, el);
            }
            Event::Text(t) => {
                // XML 1.0 end-of-line handling applies to literal text only,
                // not to characters given by reference (`&#13;`).
                let raw = t.into_inner();
                let text = if raw.contains('\r') {
                    raw.replace("\r\n", "\n").replace('\r', "\n")
                } else {
                    raw.into_owned()
                };
                push_text(doc, &mut stack, &root, before, &text)?;
            }
            Event::CData(c) => {
                let raw = c.into_inner();
                push_text(doc, &mut stack, &root, before, &raw)?;
            }
            Event::GeneralRef(r) => {
                let resolved: String = match r.resolve_char_ref() {
                    Ok(Some(ch)) => ch.to_string(),
                    Ok(None) => match quick_xml::escape::resolve_predefined_entity(&r) {
                        Some(s) => s.to_string(),
                        None => {
                            return Err(not_xml(doc, before, &format!("unknown entity &{};", &*r)));
                        }
                    },
                    Err(e) => return Err(not_xml(doc, before, &e.to_string())),
                };
                push_text(doc, &mut stack, &root, before, &resolved)?;
            }
            Event::Eof => break,
            Event::Comment(_) | Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
        }
    }
    if let Some(open) = stack.last() {
        return Err(Error::new(ErrorKind::Truncated { element: open.name.clone() })
            .with_location(Location::at_byte(doc, doc.len())));
    }
    root.ok_or_else(|| not_xml(doc, 0, "no root element"))
}

/// Counts an element and its attributes against [`MAX_NODES`], and its
/// depth against [`MAX_DEPTH`].
fn count(doc: &str, at: usize, nodes: &mut usize, el: &Element, depth: usize) -> Result<(), Error> {
    if depth > MAX_DEPTH {
        return Err(Error::new(ErrorKind::TooDeep { limit: MAX_DEPTH })
            .with_location(Location::at_byte(doc, at)));
    }
    *nodes += 1 + el.attrs.len();
    if *nodes > MAX_NODES {
        return Err(Error::new(ErrorKind::TooManyNodes { limit: MAX_NODES })
            .with_location(Location::at_byte(doc, at)));
    }
    Ok(())
}

fn element_from(
    doc: &str,
    s: &quick_xml::events::BytesStart<'_>,
    before: usize,
    stack: &[Element],
    root: &Option<Element>,
) -> Result<Element, Error> {
    if root.is_some() && stack.is_empty() {
        return Err(not_xml(doc, before, "a second root element"));
    }
    let name = s.name().as_ref().to_string();
    let mut attrs = Vec::new();
    for a in s.attributes() {
        let a = a.map_err(|e| not_xml(doc, before, &e.to_string()))?;
        let value = a
            .normalized_value(quick_xml::XmlVersion::Implicit1_0)
            .map_err(|e| not_xml(doc, before, &e.to_string()))?;
        check_chars(doc, before, &value)?;
        attrs.push((a.key.as_ref().to_string(), value.into_owned()));
    }
    Ok(Element::new(name, attrs, before))
}

/// XML 1.0 `Char`: tab, LF, CR, and everything from U+0020 except U+FFFE/FFFF.
pub(crate) fn is_xml_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r') || (c >= ' ' && c != '\u{fffe}' && c != '\u{ffff}')
}

fn check_chars(doc: &str, at: usize, text: &str) -> Result<(), Error> {
    match text.chars().find(|&c| !is_xml_char(c)) {
        None => Ok(()),
        Some(c) => {
            Err(not_xml(doc, at, &format!("character U+{:04X} is not allowed in XML", c as u32)))
        }
    }
}

fn attach(stack: &mut [Element], root: &mut Option<Element>, el: Element) {
    match stack.last_mut() {
        Some(parent) => parent.children.push(el),
        None => *root = Some(el),
    }
}

fn push_text(
    doc: &str,
    stack: &mut [Element],
    _root: &Option<Element>,
    at: usize,
    text: &str,
) -> Result<(), Error> {
    check_chars(doc, at, text)?;
    match stack.last_mut() {
        Some(el) => {
            if el.text.is_empty() {
                el.text_start = at;
            }
            el.text.push_str(text);
            Ok(())
        }
        None if text.trim().is_empty() => Ok(()),
        None => Err(not_xml(doc, at, "text outside the root element")),
    }
}
