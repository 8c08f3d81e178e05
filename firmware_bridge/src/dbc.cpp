// DBC reader: a small tokenizer (identifiers, numbers, strings, punctuation, each with its line
// and column) and a parser for the two statements osteon needs, BO_ and SG_.
#include <osteon/firmware_bridge/dbc.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

namespace osteon {

std::optional<BitField> make_bit_field(std::uint32_t start, std::uint32_t length, bool motorola,
                                       bool is_signed) noexcept {
  if (length < 1 || length > 64 || start >= 512) return std::nullopt;
  std::uint32_t end = 0;
  if (!motorola) {
    end = (start + length - 1) / 8 + 1;
  } else {
    const std::uint32_t first_take = std::min(start % 8 + 1, length);
    end = start / 8 + 1 + (length - first_take + 7) / 8;
  }
  if (end > 64) return std::nullopt;
  return BitField{static_cast<std::uint16_t>(start), static_cast<std::uint8_t>(length), motorola, is_signed,
                  static_cast<std::uint8_t>(end)};
}

const DbcSignal* DbcMessage::signal(std::string_view n) const noexcept {
  for (const auto& s : signals)
    if (s.name == n) return &s;
  return nullptr;
}
const DbcMessage* Dbc::message(std::string_view name) const noexcept {
  for (const auto& m : messages)
    if (m.name == name) return &m;
  return nullptr;
}
const DbcMessage* Dbc::message_by_id(std::uint32_t dbc_id) const noexcept {
  for (const auto& m : messages)
    if (can_key(m.id) == can_key(dbc_id)) return &m;
  return nullptr;
}

namespace {

enum class Tok : std::uint8_t { ident, number, string, punct, end };

struct Token {
  Tok kind = Tok::end;
  std::string_view text;  // for strings: without the quotes (escapes kept)
  int line = 0;
  int column = 0;         // 0: first character of its line
};

class Lexer {
 public:
  explicit Lexer(std::string_view s) : s_(s) {}

  // Next token, or an error message (unterminated string, stray character).
  std::expected<Token, std::string> next() {
    skip_space();
    Token t;
    t.line = line_;
    t.column = static_cast<int>(i_ - line_start_);
    if (i_ >= s_.size()) return t;
    const char c = s_[i_];
    const auto digit = [&](std::size_t k) { return k < s_.size() && std::isdigit(static_cast<unsigned char>(s_[k])) != 0; };
    if (std::isalpha(static_cast<unsigned char>(c)) != 0 || c == '_') {
      const std::size_t b = i_;
      while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) != 0 || s_[i_] == '_')) ++i_;
      t.kind = Tok::ident;
      t.text = s_.substr(b, i_ - b);
    } else if (digit(i_) || ((c == '-' || c == '+' || c == '.') && (digit(i_ + 1) || (s_[i_ + 1 < s_.size() ? i_ + 1 : i_] == '.' && digit(i_ + 2))))) {
      const std::size_t b = i_;
      if (c == '-' || c == '+') ++i_;
      while (i_ < s_.size() && (std::isdigit(static_cast<unsigned char>(s_[i_])) != 0 || s_[i_] == '.')) ++i_;
      if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
        std::size_t k = i_ + 1;
        if (k < s_.size() && (s_[k] == '-' || s_[k] == '+')) ++k;
        if (digit(k)) {
          i_ = k;
          while (digit(i_)) ++i_;
        }
      }
      t.kind = Tok::number;
      t.text = s_.substr(b, i_ - b);
    } else if (c == '"') {
      const std::size_t b = ++i_;
      while (i_ < s_.size() && s_[i_] != '"') {
        if (s_[i_] == '\\' && i_ + 1 < s_.size()) ++i_;
        if (s_[i_] == '\n') new_line(i_ + 1);
        ++i_;
      }
      if (i_ >= s_.size()) return std::unexpected(fmt::format("{}: unterminated string", t.line));
      t.kind = Tok::string;
      t.text = s_.substr(b, i_ - b);
      ++i_;
    } else {
      // Punctuation (":|@+-()[],;") and any other byte (non-ASCII, '{', '=' in vendor sections):
      // a one-character token. The other bytes are harmless inside skipped statements, an error
      // where a BO_/SG_ field is expected.
      t.kind = Tok::punct;
      t.text = s_.substr(i_, 1);
      ++i_;
    }
    return t;
  }

 private:
  void new_line(std::size_t at) {
    ++line_;
    line_start_ = at;
  }
  void skip_space() {
    while (i_ < s_.size()) {
      const char c = s_[i_];
      if (c == '\n') {
        new_line(i_ + 1);
        ++i_;
      } else if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
        ++i_;
      } else if (c == '/' && i_ + 1 < s_.size() && s_[i_ + 1] == '/') {  // tolerated // comments
        while (i_ < s_.size() && s_[i_] != '\n') ++i_;
      } else {
        break;
      }
    }
  }
  std::string_view s_;
  std::size_t i_ = 0;
  std::size_t line_start_ = 0;
  int line_ = 1;
};

std::string describe(const Token& t) {
  switch (t.kind) {
    case Tok::end: return "end of file";
    case Tok::string: return fmt::format("string \"{}\"", t.text);
    default: return fmt::format("'{}'", t.text);
  }
}

// Statements terminated by ';' (skipped whole, across lines).
bool is_semicolon_statement(std::string_view k) {
  static constexpr std::string_view kNames[] = {
      "CM_", "BA_DEF_", "BA_DEF_DEF_", "BA_", "VAL_", "VAL_TABLE_", "SIG_GROUP_", "SIG_VALTYPE_",
      "EV_", "ENVVAR_DATA_", "SGTYPE_", "SGTYPE_VAL_", "BA_DEF_SGTYPE_", "BA_SGTYPE_", "SIG_TYPE_REF_",
      "SG_MUL_VAL_", "BO_TX_BU_", "BA_DEF_REL_", "BA_REL_", "BA_DEF_DEF_REL_", "BU_SG_REL_", "BU_EV_REL_",
      "BU_BO_REL_", "SIG_TYPE_REF_", "CAT_DEF_", "CAT_", "FILTER", "NS_DESC_", "ENVVAR_DATA_"};
  return std::find(std::begin(kNames), std::end(kNames), k) != std::end(kNames);
}

class Parser {
 public:
  Parser(std::string_view text, const std::string& source) : lex_(text), source_(source) {}

  Result<Dbc> run() {
    Dbc dbc;
    dbc.source = source_;
    if (auto e = advance(); !e) return std::unexpected(e.error());
    DbcMessage* current = nullptr;
    while (tok_.kind != Tok::end) {
      const Token kw = tok_;
      if (kw.kind != Tok::ident) return err(ErrorKind::parse, kw.line, fmt::format("expected a keyword, got {}", describe(kw)));
      if (kw.text == "BO_") {
        auto m = message(kw);
        if (!m) return std::unexpected(m.error());
        dbc.messages.push_back(std::move(*m));
        current = &dbc.messages.back();
        continue;
      }
      if (kw.text == "SG_") {
        if (current == nullptr) return err(ErrorKind::parse, kw.line, "SG_ outside a message (no BO_ before it)");
        auto s = signal(*current);
        if (!s) return std::unexpected(s.error());
        current->signals.push_back(std::move(*s));
        continue;
      }
      current = nullptr;
      if (kw.text == "NS_") {  // "NS_ :" then indented names, no ';'
        if (auto e = skip_line(kw.line); !e) return std::unexpected(e.error());
        while (tok_.kind != Tok::end && tok_.column > 0) {
          if (auto e = advance(); !e) return std::unexpected(e.error());
        }
      } else if (is_semicolon_statement(kw.text)) {
        if (auto e = skip_statement(kw); !e) return std::unexpected(e.error());
      } else {  // VERSION, BS_, BU_, and unknown sections: one line
        if (auto e = skip_line(kw.line); !e) return std::unexpected(e.error());
      }
    }
    if (auto e = validate(dbc); !e) return std::unexpected(e.error());
    return dbc;
  }

 private:
  std::expected<void, Error> advance() {
    auto t = lex_.next();
    if (!t) return std::unexpected(Error{ErrorKind::parse, fmt::format("{}:{}", source_, t.error())});
    tok_ = *t;
    return {};
  }
  [[nodiscard]] std::unexpected<Error> err(ErrorKind k, int line, std::string_view msg) const {
    return fail(k, fmt::format("{}:{}: {}{}", source_, line, where_, msg));
  }
  std::expected<void, Error> skip_line(int line) {
    while (tok_.kind != Tok::end && tok_.line == line) {
      if (auto e = advance(); !e) return e;
    }
    return {};
  }
  std::expected<void, Error> skip_statement(const Token& kw) {
    while (tok_.kind != Tok::end && !(tok_.kind == Tok::punct && tok_.text == ";")) {
      if (tok_.kind == Tok::ident && tok_.column == 0 && tok_.line != kw.line && (tok_.text == "BO_" || tok_.text == "SG_"))
        return err(ErrorKind::parse, kw.line, fmt::format("{} statement not terminated by ';'", kw.text));
      if (auto e = advance(); !e) return e;
    }
    if (tok_.kind == Tok::end) return err(ErrorKind::parse, kw.line, fmt::format("{} statement not terminated by ';'", kw.text));
    return advance();
  }
  // Expect punctuation p on the statement's line.
  std::expected<void, Error> expect(std::string_view p, int line, std::string_view after) {
    if (tok_.kind != Tok::punct || tok_.text != p || tok_.line != line)
      return err(ErrorKind::parse, line, fmt::format("expected '{}' {}, got {}", p, after, tok_.line != line ? "end of line" : describe(tok_)));
    return advance();
  }
  std::expected<std::string_view, Error> ident(int line, std::string_view what) {
    if (tok_.kind != Tok::ident || tok_.line != line)
      return err(ErrorKind::parse, line, fmt::format("expected {}, got {}", what, tok_.line != line ? "end of line" : describe(tok_)));
    const std::string_view v = tok_.text;
    if (auto e = advance(); !e) return std::unexpected(e.error());
    return v;
  }
  std::expected<double, Error> number(int line, std::string_view what) {
    if (tok_.kind != Tok::number || tok_.line != line)
      return err(ErrorKind::parse, line, fmt::format("expected {} (a number), got {}", what, tok_.line != line ? "end of line" : describe(tok_)));
    std::string_view t = tok_.text;
    if (!t.empty() && t.front() == '+') t.remove_prefix(1);
    double v = 0;
    auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (ec != std::errc() || p != t.data() + t.size() || !std::isfinite(v))
      return err(ErrorKind::parse, line, fmt::format("bad number '{}' for {}", tok_.text, what));
    if (auto e = advance(); !e) return std::unexpected(e.error());
    return v;
  }
  std::expected<std::uint64_t, Error> unsigned_int(int line, std::string_view what) {
    if (tok_.kind != Tok::number || tok_.line != line)
      return err(ErrorKind::parse, line, fmt::format("expected {} (an unsigned integer), got {}", what, tok_.line != line ? "end of line" : describe(tok_)));
    const std::string_view t = tok_.text;
    std::uint64_t v = 0;
    auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (ec != std::errc() || p != t.data() + t.size())
      return err(ErrorKind::parse, line, fmt::format("bad {} '{}' (an unsigned integer)", what, t));
    if (auto e = advance(); !e) return std::unexpected(e.error());
    return v;
  }

  // BO_ <id> <name>: <dlc> <transmitter>
  Result<DbcMessage> message(const Token& kw) {
    where_.clear();
    const int line = kw.line;
    DbcMessage m;
    m.line = line;
    if (auto e = advance(); !e) return std::unexpected(e.error());
    auto id = unsigned_int(line, "message id");
    if (!id) return std::unexpected(id.error());
    if (*id > 0xFFFFFFFFu) return err(ErrorKind::parse, line, fmt::format("message id {} does not fit in 32 bits", *id));
    m.id = static_cast<std::uint32_t>(*id);
    auto name = ident(line, "message name");
    if (!name) return std::unexpected(name.error());
    m.name = std::string(*name);
    where_ = fmt::format("message '{}': ", m.name);
    if (auto e = expect(":", line, "after the message name"); !e) return std::unexpected(e.error());
    auto dlc = unsigned_int(line, "DLC");
    if (!dlc) return std::unexpected(dlc.error());
    if (*dlc > 64) return err(ErrorKind::invalid, line, fmt::format("DLC {} is more than 64 bytes", *dlc));
    m.dlc = static_cast<std::uint8_t>(*dlc);
    auto tx = ident(line, "transmitter node");
    if (!tx) return std::unexpected(tx.error());
    m.transmitter = std::string(*tx);
    if (tok_.kind != Tok::end && tok_.line == line) return err(ErrorKind::parse, line, fmt::format("unexpected {} after the transmitter", describe(tok_)));
    const bool ext = (m.id & kCanEffFlag) != 0;
    const std::uint32_t bare = m.id & ~kCanEffFlag;
    if (m.id != 0xC0000000u && ((ext && bare > kCanEffMask) || (!ext && bare > kCanSffMask)))
      return err(ErrorKind::invalid, line, fmt::format("id {} is neither an 11-bit id nor a 29-bit id with bit 31 set", m.id));
    return m;
  }

  // SG_ <name> [M|m<N>] : <start>|<len>@<0|1><+|-> (<factor>,<offset>) [<min>|<max>] "<unit>" <receivers>
  Result<DbcSignal> signal(const DbcMessage& msg) {
    const int line = tok_.line;
    where_ = fmt::format("message '{}': ", msg.name);
    DbcSignal s;
    s.line = line;
    if (auto e = advance(); !e) return std::unexpected(e.error());
    auto name = ident(line, "signal name");
    if (!name) return std::unexpected(name.error());
    s.name = std::string(*name);
    where_ = fmt::format("message '{}': signal '{}': ", msg.name, s.name);
    if (tok_.kind == Tok::ident && tok_.line == line) {
      const std::string_view m = tok_.text;
      if (m == "M") {
        s.mux = MuxRole::multiplexor;
      } else if (m.size() >= 2 && m[0] == 'm' && std::isdigit(static_cast<unsigned char>(m[1])) != 0) {
        std::string_view digits = m.substr(1);
        if (digits.back() == 'M') digits.remove_suffix(1);
        std::uint32_t v = 0;
        auto [p, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
        if (ec != std::errc() || p != digits.data() + digits.size())
          return err(ErrorKind::parse, line, fmt::format("bad multiplexer indicator '{}'", m));
        s.mux = MuxRole::multiplexed;
        s.mux_value = v;
      } else {
        return err(ErrorKind::parse, line, fmt::format("expected ':' or a multiplexer indicator (M, m<N>), got '{}'", m));
      }
      if (auto e = advance(); !e) return std::unexpected(e.error());
    }
    if (auto e = expect(":", line, "after the signal name"); !e) return std::unexpected(e.error());
    auto start = unsigned_int(line, "start bit");
    if (!start) return std::unexpected(start.error());
    if (auto e = expect("|", line, "after the start bit"); !e) return std::unexpected(e.error());
    auto len = unsigned_int(line, "signal length");
    if (!len) return std::unexpected(len.error());
    if (auto e = expect("@", line, "after the length"); !e) return std::unexpected(e.error());
    if (tok_.kind != Tok::number || tok_.line != line || (tok_.text != "0" && tok_.text != "1"))
      return err(ErrorKind::parse, line, fmt::format("expected byte order 0 (Motorola) or 1 (Intel) after '@', got {}", describe(tok_)));
    const bool motorola = tok_.text == "0";
    if (auto e = advance(); !e) return std::unexpected(e.error());
    if (tok_.kind != Tok::punct || tok_.line != line || (tok_.text != "+" && tok_.text != "-"))
      return err(ErrorKind::parse, line, fmt::format("expected '+' (unsigned) or '-' (signed) after the byte order, got {}", describe(tok_)));
    const bool is_signed = tok_.text == "-";
    if (auto e = advance(); !e) return std::unexpected(e.error());
    if (*len < 1 || *len > 64) return err(ErrorKind::invalid, line, fmt::format("length {} is not 1..64 bits", *len));
    auto field = make_bit_field(static_cast<std::uint32_t>(std::min<std::uint64_t>(*start, 100000)), static_cast<std::uint32_t>(*len), motorola, is_signed);
    if (!field) return err(ErrorKind::invalid, line, fmt::format("start bit {} with length {} does not fit in 64 bytes", *start, *len));
    s.field = *field;
    if (auto e = expect("(", line, "before the factor"); !e) return std::unexpected(e.error());
    auto factor = number(line, "factor");
    if (!factor) return std::unexpected(factor.error());
    if (auto e = expect(",", line, "after the factor"); !e) return std::unexpected(e.error());
    auto offset = number(line, "offset");
    if (!offset) return std::unexpected(offset.error());
    if (auto e = expect(")", line, "after the offset"); !e) return std::unexpected(e.error());
    if (auto e = expect("[", line, "before the minimum"); !e) return std::unexpected(e.error());
    auto lo = number(line, "minimum");
    if (!lo) return std::unexpected(lo.error());
    if (auto e = expect("|", line, "after the minimum"); !e) return std::unexpected(e.error());
    auto hi = number(line, "maximum");
    if (!hi) return std::unexpected(hi.error());
    if (auto e = expect("]", line, "after the maximum"); !e) return std::unexpected(e.error());
    s.factor = *factor;
    s.offset = *offset;
    s.minimum = *lo;
    s.maximum = *hi;
    if (tok_.kind != Tok::string || tok_.line != line)
      return err(ErrorKind::parse, line, fmt::format("expected the unit string, got {}", tok_.line != line ? "end of line" : describe(tok_)));
    s.unit = std::string(tok_.text);
    if (auto e = advance(); !e) return std::unexpected(e.error());
    // Receivers: names separated by commas, to the end of the line (the string may have ended
    // on a later line if it held a newline: receivers follow it on that line).
    const int rline = tok_.line;
    while (tok_.kind != Tok::end && tok_.line == rline && !(tok_.kind == Tok::ident && tok_.column == 0)) {
      if (tok_.kind == Tok::ident) {
        s.receivers.emplace_back(tok_.text);
      } else if (!(tok_.kind == Tok::punct && tok_.text == ",")) {
        return err(ErrorKind::parse, line, fmt::format("unexpected {} in the receiver list", describe(tok_)));
      }
      if (auto e = advance(); !e) return std::unexpected(e.error());
    }
    if (s.receivers.empty()) return err(ErrorKind::parse, line, "missing receiver (use Vector__XXX for none)");
    return s;
  }

  std::expected<void, Error> validate(Dbc& dbc) {
    // The pseudo-message of unassigned signals (VECTOR__INDEPENDENT_SIG_MSG) is not a frame.
    std::erase_if(dbc.messages, [](const DbcMessage& m) { return m.id == 0xC0000000u; });
    for (std::size_t i = 0; i < dbc.messages.size(); ++i) {
      const DbcMessage& m = dbc.messages[i];
      where_ = fmt::format("message '{}': ", m.name);
      for (std::size_t j = 0; j < i; ++j) {
        if (can_key(dbc.messages[j].id) == can_key(m.id))
          return err(ErrorKind::invalid, m.line, fmt::format("id {:#x} already used by message '{}' (line {})", m.id, dbc.messages[j].name, dbc.messages[j].line));
        if (dbc.messages[j].name == m.name)
          return err(ErrorKind::invalid, m.line, fmt::format("name already used at line {}", dbc.messages[j].line));
      }
      int multiplexors = 0;
      for (std::size_t k = 0; k < m.signals.size(); ++k) {
        const DbcSignal& s = m.signals[k];
        where_ = fmt::format("message '{}': signal '{}': ", m.name, s.name);
        if (s.field.end_byte > m.dlc)
          return err(ErrorKind::invalid, s.line, fmt::format("needs {} bytes, more than the message's DLC {}", s.field.end_byte, m.dlc));
        for (std::size_t q = 0; q < k; ++q)
          if (m.signals[q].name == s.name) return err(ErrorKind::invalid, s.line, fmt::format("name already used at line {}", m.signals[q].line));
        if (s.mux == MuxRole::multiplexor && ++multiplexors > 1) return err(ErrorKind::invalid, s.line, "a second multiplexor (M) in the message");
      }
      for (const DbcSignal& s : m.signals) {
        where_ = fmt::format("message '{}': signal '{}': ", m.name, s.name);
        if (s.mux == MuxRole::multiplexed && multiplexors == 0)
          return err(ErrorKind::invalid, s.line, fmt::format("multiplexed (m{}) but the message has no multiplexor (M)", s.mux_value));
      }
    }
    return {};
  }

  Lexer lex_;
  const std::string& source_;
  Token tok_;
  std::string where_;
};

}  // namespace

Result<Dbc> parse_dbc(std::string_view text, const std::string& source) { return Parser(text, source).run(); }

Result<Dbc> load_dbc(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(ErrorKind::io, fmt::format("{}: cannot open", path.string()));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return fail(ErrorKind::io, fmt::format("{}: read error", path.string()));
  return parse_dbc(ss.str(), path.string());
}

}  // namespace osteon
