#include "formats/vtk/xml_lite.hpp"

#include <algorithm>
#include <cstdint>

#include "formats/error.hpp"

namespace endoproto::vtk {

const std::string* XmlElement::attribute(std::string_view key) const {
  for (const auto& [k, v] : attributes)
    if (k == key) return &v;
  return nullptr;
}

std::vector<const XmlElement*> XmlDocument::children(const XmlElement& e, std::string_view name) const {
  std::vector<const XmlElement*> out;
  for (std::size_t c : e.children)
    if (elements[c].name == name) out.push_back(&elements[c]);
  return out;
}

const XmlElement* XmlDocument::child(const XmlElement& e, std::string_view name) const {
  for (std::size_t c : e.children)
    if (elements[c].name == name) return &elements[c];
  return nullptr;
}

namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

bool is_name_start(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_' || c == ':' ||
         static_cast<unsigned char>(c) >= 0x80;
}

bool is_name_char(char c) { return is_name_start(c) || (c >= '0' && c <= '9') || c == '-' || c == '.'; }

void append_utf8(std::string& out, std::uint32_t cp) {
  if (cp < 0x80) {
    out += static_cast<char>(cp);
  } else if (cp < 0x800) {
    out += static_cast<char>(0xC0 | (cp >> 6));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += static_cast<char>(0xE0 | (cp >> 12));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (cp >> 18));
    out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (cp & 0x3F));
  }
}

class Parser {
 public:
  Parser(std::string_view src, std::string_view where, std::size_t max_depth)
      : src_(src), where_(where), max_depth_(max_depth) {}

  XmlDocument run() {
    if (src_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;
    std::vector<std::size_t> stack;
    bool root_done = false;
    while (pos_ < src_.size() && !root_done) {
      if (src_[pos_] != '<') {
        const std::size_t end = std::min(src_.find('<', pos_), src_.size());
        const std::string_view text = src_.substr(pos_, end - pos_);
        if (!stack.empty()) {
          doc_.elements[stack.back()].text.push_back(text);
        } else if (!std::all_of(text.begin(), text.end(), is_space)) {
          error("character data outside the root element");
        }
        pos_ = end;
        continue;
      }
      if (starts("<!--")) {
        skip_past("-->", "unterminated comment");
      } else if (starts("<?")) {
        skip_past("?>", "unterminated processing instruction");
      } else if (starts("<![CDATA[")) {
        if (stack.empty()) error("CDATA section outside the root element");
        const std::size_t begin = pos_ + 9;
        skip_past("]]>", "unterminated CDATA section");
        doc_.elements[stack.back()].text.push_back(src_.substr(begin, pos_ - 3 - begin));
      } else if (starts("<!")) {
        if (!stack.empty() || !doc_.elements.empty()) error("declaration inside the document");
        skip_past(">", "unterminated declaration");
      } else if (starts("</")) {
        pos_ += 2;
        const std::string_view name = parse_name();
        if (stack.empty() || doc_.elements[stack.back()].name != name) {
          std::string what = "closing tag </";
          what += name;
          what += "> does not match ";
          if (stack.empty()) {
            what += "any open element";
          } else {
            what += '<';
            what += doc_.elements[stack.back()].name;
            what += '>';
          }
          error(what);
        }
        skip_spaces();
        expect('>');
        stack.pop_back();
        if (stack.empty()) root_done = true;
      } else {
        if (stack.empty() && !doc_.elements.empty()) error("second root element");
        const bool open = parse_start_tag(stack);
        if (!open && stack.empty()) root_done = true;
        if (open && doc_.elements[stack.back()].name == "AppendedData") {
          // Raw appended bytes may contain '<' or anything else: the section is not markup.
          skip_spaces();
          if (pos_ >= src_.size() || src_[pos_] != '_') error("<AppendedData> does not start with '_'");
          doc_.appended_offset = pos_ + 1;
          return std::move(doc_);
        }
      }
    }
    if (doc_.elements.empty()) error("no root element");
    if (!stack.empty())
      error("end of file inside <" + std::string(doc_.elements[stack.back()].name) + ">");
    return std::move(doc_);
  }

 private:
  [[noreturn]] void error(const std::string& what) {
    fail(where_, "XML", "line " + std::to_string(line_at(pos_)) + ": " + what);
  }

  std::size_t line_at(std::size_t pos) {
    pos = std::min(pos, src_.size());
    if (pos < line_pos_) {
      line_pos_ = 0;
      line_ = 1;
    }
    line_ += static_cast<std::size_t>(std::count(src_.begin() + line_pos_, src_.begin() + pos, '\n'));
    line_pos_ = pos;
    return line_;
  }

  bool starts(std::string_view s) const { return src_.compare(pos_, s.size(), s) == 0; }

  void skip_past(std::string_view end, const char* what) {
    const std::size_t p = src_.find(end, pos_);
    if (p == std::string_view::npos) error(what);
    pos_ = p + end.size();
  }

  void skip_spaces() {
    while (pos_ < src_.size() && is_space(src_[pos_])) ++pos_;
  }

  void expect(char c) {
    if (pos_ >= src_.size()) error(std::string("end of file where '") + c + "' was expected");
    if (src_[pos_] != c) error(std::string("'") + c + "' expected");
    ++pos_;
  }

  std::string_view parse_name() {
    const std::size_t begin = pos_;
    if (pos_ >= src_.size() || !is_name_start(src_[pos_])) error("name expected");
    while (pos_ < src_.size() && is_name_char(src_[pos_])) ++pos_;
    return src_.substr(begin, pos_ - begin);
  }

  std::string decode_entities(std::string_view raw) {
    std::string out;
    out.reserve(raw.size());
    for (std::size_t i = 0; i < raw.size(); ++i) {
      if (raw[i] != '&') {
        out += raw[i];
        continue;
      }
      const std::size_t semi = raw.find(';', i);
      if (semi == std::string_view::npos) error("unterminated entity in attribute value");
      const std::string_view ent = raw.substr(i + 1, semi - i - 1);
      if (ent == "lt") out += '<';
      else if (ent == "gt") out += '>';
      else if (ent == "amp") out += '&';
      else if (ent == "quot") out += '"';
      else if (ent == "apos") out += '\'';
      else if (ent.size() > 1 && ent[0] == '#') {
        const bool hex = ent[1] == 'x' || ent[1] == 'X';
        const std::string_view digits = ent.substr(hex ? 2 : 1);
        if (digits.empty() || digits.size() > 8) error("bad character reference &" + std::string(ent) + ";");
        std::uint32_t cp = 0;
        for (char c : digits) {
          int d;
          if (c >= '0' && c <= '9') d = c - '0';
          else if (hex && c >= 'a' && c <= 'f') d = c - 'a' + 10;
          else if (hex && c >= 'A' && c <= 'F') d = c - 'A' + 10;
          else error("bad character reference &" + std::string(ent) + ";");
          cp = cp * (hex ? 16 : 10) + static_cast<std::uint32_t>(d);
        }
        if (cp == 0 || cp > 0x10FFFF) error("bad character reference &" + std::string(ent) + ";");
        append_utf8(out, cp);
      } else {
        error("unknown entity &" + std::string(ent) + ";");
      }
      i = semi;
    }
    return out;
  }

  // Returns true when the element stays open (not "<x/>"); it is then on the stack.
  bool parse_start_tag(std::vector<std::size_t>& stack) {
    const std::size_t tag_pos = pos_;
    ++pos_;  // '<'
    XmlElement e;
    e.name = parse_name();
    e.line = line_at(tag_pos);
    while (true) {
      const std::size_t before = pos_;
      skip_spaces();
      if (pos_ >= src_.size()) error("end of file inside <" + std::string(e.name) + ">");
      if (starts("/>")) {
        pos_ += 2;
        add(std::move(e), stack, false);
        return false;
      }
      if (src_[pos_] == '>') {
        ++pos_;
        add(std::move(e), stack, true);
        return true;
      }
      if (pos_ == before) error("space expected between attributes of <" + std::string(e.name) + ">");
      const std::string_view key = parse_name();
      skip_spaces();
      expect('=');
      skip_spaces();
      if (pos_ >= src_.size() || (src_[pos_] != '"' && src_[pos_] != '\''))
        error("attribute " + std::string(key) + " of <" + std::string(e.name) + "> has no quoted value");
      const char quote = src_[pos_++];
      const std::size_t end = src_.find(quote, pos_);
      if (end == std::string_view::npos) error("unterminated value of attribute " + std::string(key));
      const std::string_view raw = src_.substr(pos_, end - pos_);
      if (raw.find('<') != std::string_view::npos) error("'<' in value of attribute " + std::string(key));
      if (e.attribute(key)) error("attribute " + std::string(key) + " repeated in <" + std::string(e.name) + ">");
      e.attributes.emplace_back(key, decode_entities(raw));
      pos_ = end + 1;
    }
  }

  void add(XmlElement&& e, std::vector<std::size_t>& stack, bool open) {
    const std::size_t index = doc_.elements.size();
    doc_.elements.push_back(std::move(e));
    if (!stack.empty()) doc_.elements[stack.back()].children.push_back(index);
    if (open) {
      if (stack.size() >= max_depth_)
        error("elements nested deeper than " + std::to_string(max_depth_) + " levels");
      stack.push_back(index);
    }
  }

  std::string_view src_;
  std::string_view where_;
  std::size_t max_depth_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
  std::size_t line_pos_ = 0;
  XmlDocument doc_;
};

}  // namespace

XmlDocument parse_xml(std::string_view source, std::string_view where, std::size_t max_depth) {
  return Parser(source, where, max_depth).run();
}

}  // namespace endoproto::vtk
