#pragma once
// Escaping text for the reports and pages the tools write: CSV fields, HTML, LaTeX.
#include <string>

namespace ne::text {

std::string csv_field(const std::string& s);    // quoted (and inner quotes doubled) when it holds , " or a newline
std::string html_escape(const std::string& s);  // < > & " as entities
std::string latex_escape(const std::string& s); // _ % & # $ { } backslash-escaped

}  // namespace ne::text
