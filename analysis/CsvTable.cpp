#include "analysis/CsvTable.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "engine/Error.hpp"
#include "io/TextFile.hpp"

namespace grainfork::analysis {

namespace {

// Splits one line into fields; false if a quoted field is not closed.
bool split_record(std::string_view line, std::vector<std::string>& out) {
    out.clear();
    std::string field;
    bool quoted = false, was_quoted = false;
    for (std::size_t k = 0; k < line.size(); ++k) {
        const char c = line[k];
        if (quoted) {
            if (c == '"') {
                if (k + 1 < line.size() && line[k + 1] == '"') {
                    field += '"';
                    ++k;
                } else {
                    quoted = false;
                }
            } else {
                field += c;
            }
        } else if (c == '"' && field.empty() && !was_quoted) {
            quoted = was_quoted = true;
        } else if (c == ',') {
            out.push_back(std::move(field));
            field.clear();
            was_quoted = false;
        } else {
            field += c;
        }
    }
    if (quoted) return false;
    out.push_back(std::move(field));
    return true;
}

bool parse_number(const std::string& s, double& v) {
    if (s.empty()) {
        v = std::numeric_limits<double>::quiet_NaN();
        return true;
    }
    // strtod accepts "nan", "inf", "-inf" (any case) as well as ordinary numbers.
    const char* begin = s.c_str();
    char* end = nullptr;
    errno = 0;
    v = std::strtod(begin, &end);
    while (end && (*end == ' ' || *end == '\t')) ++end;
    // ERANGE on an underflow (a denormal like 1e-320) still gives the right value; only
    // overflow is an error, and strtod then returns ±HUGE_VAL = ±inf, which we keep.
    return end != begin && *end == '\0';
}

}  // namespace

CsvTable CsvTable::parse(std::string_view text, const std::string& name) {
    CsvTable t;
    t.name_ = name;
    std::size_t pos = 0, line_no = 0;
    std::vector<std::string> fields;
    while (pos < text.size()) {
        std::size_t eol = text.find('\n', pos);
        if (eol == std::string_view::npos) eol = text.size();
        std::string_view line = text.substr(pos, eol - pos);
        pos = eol + 1;
        ++line_no;
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        if (line.find_first_not_of(" \t") == std::string_view::npos) continue;
        if (!split_record(line, fields))
            throw Error(name + ": line " + std::to_string(line_no) + ": unterminated quoted field");
        if (t.header_.empty()) {
            t.header_ = fields;
            continue;
        }
        if (fields.size() != t.header_.size())
            throw Error(name + ": line " + std::to_string(line_no) + ": " +
                        std::to_string(fields.size()) + " fields, the header has " +
                        std::to_string(t.header_.size()) +
                        " (a truncated line of a file still being written?)");
        t.rows_.push_back(fields);
    }
    if (t.header_.empty()) throw Error(name + ": empty CSV file (no header line)");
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
    return numbers(name, std::vector<bool>(rows_.size(), true));
}

std::vector<double> CsvTable::numbers(std::string_view name, const std::vector<bool>& keep) const {
    const std::size_t c = column(name);
    std::vector<double> v;
    v.reserve(rows_.size());
    for (std::size_t r = 0; r < rows_.size(); ++r) {
        if (r < keep.size() && !keep[r]) continue;
        double x = 0.0;
        if (!parse_number(rows_[r][c], x))
            throw Error(name_ + ": row " + std::to_string(r + 1) + ", column '" +
                        std::string(name) + "': '" + rows_[r][c] + "' is not a number");
        v.push_back(x);
    }
    return v;
}

std::vector<std::string> CsvTable::strings(std::string_view name) const {
    const std::size_t c = column(name);
    std::vector<std::string> v;
    v.reserve(rows_.size());
    for (const auto& r : rows_) v.push_back(r[c]);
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
