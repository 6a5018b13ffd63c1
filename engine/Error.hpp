#pragma once
#include <stdexcept>
#include <string>

namespace grainfork {

/// The one exception type for user errors (bad config, bad file, bad parameter). Its message
/// names the field or file, the offending value and what is allowed. The CLI maps it to exit 2.
class Error : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

/// A numerical blow-up detected by the engine (NaN, or an overlap beyond the allowed fraction).
/// The CLI maps it to exit 3.
class BlowUp : public Error {
  public:
    using Error::Error;
};

/// A failure of the file system while data were read or written (disk full, quota exceeded, an
/// I/O error, a file too large): the input was fine, the run failed. The message names the
/// file. The CLI maps it to exit 1 (io/FileError.hpp decides which errors are of this kind).
class IoError : public Error {
  public:
    using Error::Error;
};

/// Throws Error("<field> = <value>: must be <allowed>") unless `ok`.
void require(bool ok, const std::string& field, double value, const std::string& allowed);

}  // namespace grainfork
