#pragma once
#include <cstddef>
#include <deque>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace grainfork::analysis {

/// A CSV table as the run directory holds them (thermo.csv, branch timeseries.csv, the analysis
/// tables): a header line of column names, then one record per line. Fields may be quoted
/// (RFC 4180: "a, b" and "" for a literal quote); no field spans lines. Blank lines are
/// skipped. A record with more or fewer fields than the header is an error that names the line,
/// except for a last line without its line break (a file still being written, or its writer
/// killed mid-line): that one is dropped and truncated_last_line() says so.
class CsvTable {
  public:
    /// Parses `text`; grainfork::Error naming `name` and the line on a malformed record.
    static CsvTable parse(std::string text, const std::string& name);
    /// Reads and parses `file`; grainfork::Error if it cannot be read or is malformed.
    static CsvTable read(const std::filesystem::path& file);

    const std::vector<std::string>& header() const { return header_; }
    std::size_t rows() const { return header_.empty() ? 0 : cells_.size() / header_.size(); }
    /// True if an unterminated last line with the wrong number of fields was dropped.
    bool truncated_last_line() const { return truncated_; }
    bool has(std::string_view column) const { return find(column).has_value(); }
    std::optional<std::size_t> find(std::string_view column) const;

    /// The field (unquoted) at `row`, `column`; valid as long as the table.
    std::string_view cell(std::size_t row, std::size_t column) const {
        return cells_[row * header_.size() + column];
    }
    /// Column `name` as numbers: "nan", "inf", "-inf" and an empty field are accepted (empty
    /// reads as NaN); grainfork::Error if the column is missing or a field is not a number.
    std::vector<double> numbers(std::string_view name) const;
    /// Column `name` as numbers restricted to the rows where `keep[row]` is true.
    std::vector<double> numbers(std::string_view name, const std::vector<bool>& keep) const;
    std::vector<std::string> strings(std::string_view name) const;

  private:
    // Compact for long tables (a paper-rate thermo.csv has ~1e6 rows): the fields are views into
    // the file's text, or into `unquoted_` for the few quoted fields.
    // Shared, so that copies and moves of the table keep the views valid (a moved short
    // std::string would move its inline buffer).
    std::string name_;
    std::shared_ptr<const std::string> text_;
    std::shared_ptr<std::deque<std::string>> unquoted_;
    std::vector<std::string> header_;
    std::vector<std::string_view> cells_;  ///< row-major, header_.size() per row
    bool truncated_ = false;
    std::size_t column(std::string_view name) const;
};

/// A field for a CSV record: quoted (RFC 4180) if it holds a comma, a quote or a line break;
/// line breaks are replaced by "; " first so that every record stays on one line.
std::string csv_field(std::string_view text);

/// A number for a CSV table or a message: 12 significant digits, "nan", "inf" or "-inf".
std::string csv_number(double v);

}  // namespace grainfork::analysis
