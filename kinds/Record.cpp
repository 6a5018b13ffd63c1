#include "kinds/Record.hpp"

#include <cstdio>

#include "engine/Error.hpp"

namespace grainfork {

void Record::add(std::uint64_t step, std::initializer_list<double> values) {
    if (values.size() != columns_.size())
        throw Error("Record::add: " + std::to_string(values.size()) + " values for " +
                    std::to_string(columns_.size()) + " columns");
    step_.push_back(step);
    values_.insert(values_.end(), values.begin(), values.end());
}

void Record::reserve(std::size_t rows) {
    step_.reserve(rows);
    values_.reserve(rows * columns_.size());
}

bool Record::has(std::string_view name) const {
    if (name == "step") return true;
    for (const auto& c : columns_)
        if (c == name) return true;
    return false;
}

std::vector<double> Record::numbers(std::string_view name) const {
    std::vector<double> out;
    out.reserve(rows());
    if (name == "step") {
        for (std::uint64_t s : step_) out.push_back(static_cast<double>(s));
        return out;
    }
    for (std::size_t c = 0; c < columns_.size(); ++c)
        if (columns_[c] == name) {
            for (std::size_t r = 0; r < rows(); ++r) out.push_back(at(r, c));
            return out;
        }
    throw Error("record: no column '" + std::string(name) + "'");
}

std::string Record::csv() const {
    std::string out = "step";
    for (const auto& c : columns_) out += "," + c;
    out += '\n';
    out.reserve(out.size() + rows() * (8 + 23 * columns_.size()));
    char buf[40];
    for (std::size_t r = 0; r < rows(); ++r) {
        out += std::to_string(step_[r]);
        for (std::size_t c = 0; c < columns_.size(); ++c) {
            std::snprintf(buf, sizeof buf, "%.17g", at(r, c));
            out += ',';
            out += buf;
        }
        out += '\n';
    }
    return out;
}

}  // namespace grainfork
