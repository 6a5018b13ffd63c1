#include "analysis/CsvTable.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "engine/Error.hpp"
#include "io/TextFile.hpp"

namespace grainfork::analysis {

namespace {

// Splits one line into fields (views into `line`, or into `store` for a quoted field that
// had to be unescaped); false if a quoted field is not closed.
bool split_record(std::string_view line, std::vector<std::string_view>& out,
                  std::deque<std::string>& store) {
    out.clear();
    std::size_t k = 0;
    while (true) {
        if (k < line.size() && line[k] == '"') {
            std::string field;
            ++k;
            bool closed = false;
            while (k < line.size()) {
                if (line[k] == '"') {
                    if (k + 1 < line.size() && line[k + 1] == '"') {
                        field += '"';
                        k += 2;
                        continue;
                    }
                    closed = true;
                    ++k;
                    break;
                }
                field += line[k++];
            }
            if (!closed) return false;
            // anything between the closing quote and the comma is kept, as a lenient reader would
            const std::size_t comma = line.find(',', k);
            const std::size_t end = comma == std::string_view::npos ? line.size() : comma;
            field.append(line.substr(k, end - k));
            store.push_back(std::move(field));
            out.emplace_back(store.back());
            if (comma == std::string_view::npos) return true;
            k = comma + 1;
        } else {
            const std::size_t comma = line.find(',', k);
            if (comma == std::string_view::npos) {
                out.push_back(line.substr(k));
                return true;
            }
            out.push_back(line.substr(k, comma - k));
            k = comma + 1;
        }
    }
}

bool parse_number(std::string_view s, double& v) {
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
    if (s.empty()) {
        v = std::numeric_limits<double>::quiet_NaN();
        return true;
    }
    // strtod needs a terminated string; numbers are short, so a stack copy does.
    char buf[64];
    if (s.size() >= sizeof buf) return false;
    std::memcpy(buf, s.data(), s.size());
    buf[s.size()] = '\0';
    // strtod accepts "nan", "inf", "-inf" (any case) as well as ordinary numbers; an overflow
    // gives ±inf, which is kept, an underflow the (denormal or zero) value.
    char* end = nullptr;
    v = std::strtod(buf, &end);
    return end != buf && *end == '\0';
}

}  // namespace

CsvTable CsvTable::parse(std::string text, const std::string& name) {
    CsvTable t;
    t.name_ = name;
    t.text_ = std::make_shared<const std::string>(std::move(text));
    t.unquoted_ = std::make_shared<std::deque<std::string>>();
    const std::string_view all(*t.text_);
    std::size_t pos = 0, line_no = 0;
    std::vector<std::string_view> fields;
    bool have_header = false;
    while (pos < all.size()) {
        std::size_t eol = all.find('\n', pos);
        const bool terminated = eol != std::string_view::npos;
        if (!terminated) eol = all.size();
        std::string_view line = all.substr(pos, eol - pos);
        pos = eol + 1;
        ++line_no;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (line.find_first_not_of(" \t") == std::string_view::npos) continue;
        const bool ok = split_record(line, fields, *t.unquoted_);
        if (have_header && !terminated && (!ok || fields.size() != t.header_.size())) {
            t.truncated_ = true;  // the writer has not finished this line
            break;
        }
        if (!ok)
            throw Error(name + ": line " + std::to_string(line_no) + ": unterminated quoted field");
        if (!have_header) {
            for (auto f : fields) t.header_.emplace_back(f);
            have_header = true;
            continue;
        }
        if (fields.size() != t.header_.size())
            throw Error(name + ": line " + std::to_string(line_no) + ": " +
                        std::to_string(fields.size()) + " fields, the header has " +
                        std::to_string(t.header_.size()) + ": malformed record");
        t.cells_.insert(t.cells_.end(), fields.begin(), fields.end());
    }
    if (!have_header) throw Error(name + ": empty CSV file (no header line)");
    return t;
}

CsvTable CsvTable::read(const std::filesystem::path& file) {
    return parse(read_text(file), file.string());
}

std::optional<std::size_t> CsvTable::find(std::string_view column) const {
    for (std::size_t k = 0; k < header_.size(); ++k)
        if (header_[k] == column) return k;
    return std::nullopt;
}

std::size_t CsvTable::column(std::string_view name) const {
    const auto k = find(name);
    if (!k) throw Error(name_ + ": no column '" + std::string(name) + "'");
    return *k;
}

std::vector<double> CsvTable::numbers(std::string_view name) const {
    return numbers(name, std::vector<bool>(rows(), true));
}

std::vector<double> CsvTable::numbers(std::string_view name, const std::vector<bool>& keep) const {
    const std::size_t c = column(name);
    std::vector<double> v;
    v.reserve(rows());
    for (std::size_t r = 0; r < rows(); ++r) {
        if (r < keep.size() && !keep[r]) continue;
        double x = 0.0;
        if (!parse_number(cell(r, c), x))
            throw Error(name_ + ": row " + std::to_string(r + 1) + ", column '" +
                        std::string(name) + "': '" + std::string(cell(r, c)) + "' is not a number");
        v.push_back(x);
    }
    return v;
}

std::vector<std::string> CsvTable::strings(std::string_view name) const {
    const std::size_t c = column(name);
    std::vector<std::string> v;
    v.reserve(rows());
    for (std::size_t r = 0; r < rows(); ++r) v.emplace_back(cell(r, c));
    return v;
}

std::string csv_field(std::string_view text) {
    std::string s;
    for (std::size_t k = 0; k < text.size(); ++k) {
        const char c = text[k];
        if (c == '\r') continue;
        if (c == '\n') {
            if (k + 1 < text.size()) s += "; ";
            continue;
        }
        s += c;
    }
    if (s.find_first_of(",\"") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) {
        if (c == '"') q += '"';
        q += c;
    }
    return q + "\"";
}

std::string csv_number(double v) {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.12g", v);
    return buf;
}

}  // namespace grainfork::analysis
