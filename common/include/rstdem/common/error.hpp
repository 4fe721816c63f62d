#pragma once
// Errors that tell the user exactly where bad input is: file, line and field.
#include <stdexcept>
#include <string>

namespace rstdem {

/// Input error with location. what() reads "FILE:LINE: field 'FIELD': MESSAGE" (line and field optional).
class InputError : public std::runtime_error {
public:
  InputError(std::string file, long line, std::string field, const std::string& message);
  const std::string& file() const { return file_; }
  long line() const { return line_; }          ///< 1-based; 0 when the error is not tied to a line
  const std::string& field() const { return field_; }

private:
  std::string file_;
  long line_;
  std::string field_;
};

/// Parse a decimal number in the C locale; rejects trailing text, empty strings and decimal commas.
/// Throws InputError(file, line, field, ...) on failure.
double parse_double(const std::string& text, const std::string& file, long line, const std::string& field);
long parse_long(const std::string& text, const std::string& file, long line, const std::string& field);

}  // namespace rstdem
