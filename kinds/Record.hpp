#pragma once
#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

namespace grainfork {

/// Named numeric columns of a branch record: the recorder's Record in the branch process, the
/// columns of its timeseries.csv in the analysis. The analysis of a kind reads only through
/// this, so both see the same numbers (timeseries.csv holds 17 significant digits).
class Columns {
  public:
    virtual ~Columns() = default;
    virtual bool has(std::string_view name) const = 0;
    /// The column; grainfork::Error naming it if it is missing.
    virtual std::vector<double> numbers(std::string_view name) const = 0;
};

/// What a branch recorded (docs/branches.md, timeseries.csv): one row per recorded state, its
/// step counted from the branch start, and one value per column.
class Record final : public Columns {
  public:
    explicit Record(std::vector<std::string> columns = {}) : columns_(std::move(columns)) {}
    const std::vector<std::string>& columns() const { return columns_; }
    std::size_t rows() const { return step_.size(); }
    std::uint64_t step(std::size_t row) const { return step_[row]; }
    double at(std::size_t row, std::size_t column) const {
        return values_[row * columns_.size() + column];
    }
    /// Appends a row; `values` in the order of columns().
    void add(std::uint64_t step, std::initializer_list<double> values);
    void reserve(std::size_t rows);

    bool has(std::string_view name) const override;
    std::vector<double> numbers(std::string_view name) const override;

    /// timeseries.csv: "step,<columns>", then the rows, steps as integers and values with 17
    /// significant digits, "\n" line ends.
    std::string csv() const;

  private:
    std::vector<std::string> columns_;
    std::vector<std::uint64_t> step_;
    std::vector<double> values_;  // row-major
};

}  // namespace grainfork
