#include "formats/volume_io/dicom_values.hpp"

#include <gdcmDataElement.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmTrace.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "formats/error.hpp"

namespace endoproto::dicom {

std::optional<std::string> raw_value(const gdcm::DataSet& ds, const gdcm::Tag& tag) {
  if (!ds.FindDataElement(tag)) return std::nullopt;
  const gdcm::DataElement& de = ds.GetDataElement(tag);
  const gdcm::ByteValue* bv = de.GetByteValue();
  if (de.IsEmpty() || !bv || bv->GetLength() == 0) return std::nullopt;
  return std::string(bv->GetPointer(), bv->GetLength());
}

std::string trimmed(std::string s) {
  const auto pad = [](char c) { return c == ' ' || c == '\0'; };
  while (!s.empty() && pad(s.back())) s.pop_back();
  size_t b = 0;
  while (b < s.size() && pad(s[b])) ++b;
  return s.substr(b);
}

std::string printable(std::string s) {
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
  return s;
}

std::string text_value(const gdcm::DataSet& ds, const gdcm::Tag& tag) {
  const auto raw = raw_value(ds, tag);
  return raw ? trimmed(*raw) : std::string();
}

std::optional<unsigned> us_value(const gdcm::DataSet& ds, const gdcm::Tag& tag, const std::string& where,
                                 const std::string& field) {
  const auto raw = raw_value(ds, tag);
  if (!raw) return std::nullopt;
  if (raw->size() != 2) fail(where, field, "holds " + std::to_string(raw->size()) + " bytes, expected 2 (US)");
  std::uint16_t v;
  std::memcpy(&v, raw->data(), 2);
  return v;
}

std::optional<std::vector<double>> numbers(const gdcm::DataSet& ds, const gdcm::Tag& tag, size_t count,
                                           const std::string& where, const std::string& field) {
  const auto raw = raw_value(ds, tag);
  if (!raw) return std::nullopt;
  std::vector<double> out;
  size_t start = 0;
  while (start <= raw->size()) {
    size_t end = raw->find('\\', start);
    if (end == std::string::npos) end = raw->size();
    const std::string item = trimmed(raw->substr(start, end - start));
    char* stop = nullptr;
    const double x = std::strtod(item.c_str(), &stop);
    if (item.empty() || stop != item.c_str() + item.size() || !std::isfinite(x))
      fail(where, field, "value \"" + printable(item.substr(0, 40)) + "\" is not a finite number");
    out.push_back(x);
    if (out.size() > count) break;
    start = end + 1;
  }
  if (out.size() != count)
    fail(where, field, "holds " + std::string(out.size() > count ? "more than " : "") + std::to_string(out.size()) +
                           " values, expected " + std::to_string(count));
  return out;
}

namespace {

// A sequence read as UN or as bytes (implicit VR, defined length) is parsed on request.
gdcm::SmartPointer<gdcm::SequenceOfItems> sequence_of(const gdcm::DataSet& ds, const gdcm::Tag& tag) {
  if (!ds.FindDataElement(tag)) return nullptr;
  const gdcm::DataElement& de = ds.GetDataElement(tag);
  if (de.IsEmpty()) return nullptr;
  try {
    return de.GetValueAsSQ();
  } catch (const std::exception&) {
    return nullptr;
  }
}

}  // namespace

std::optional<gdcm::DataSet> sequence_item(const gdcm::DataSet& ds, const gdcm::Tag& tag, size_t index) {
  const auto sq = sequence_of(ds, tag);
  if (!sq || index >= sq->GetNumberOfItems()) return std::nullopt;
  return sq->GetItem(index + 1).GetNestedDataSet();  // GDCM counts items from 1
}

std::vector<gdcm::DataSet> sequence_items(const gdcm::DataSet& ds, const gdcm::Tag& tag) {
  std::vector<gdcm::DataSet> items;
  if (const auto sq = sequence_of(ds, tag))
    for (size_t n = 1; n <= sq->GetNumberOfItems(); ++n) items.push_back(sq->GetItem(n).GetNestedDataSet());
  return items;
}

QuietGdcm::QuietGdcm() : warning_(gdcm::Trace::GetWarningFlag()), error_(gdcm::Trace::GetErrorFlag()) {
  gdcm::Trace::WarningOff();
  gdcm::Trace::ErrorOff();
}

QuietGdcm::~QuietGdcm() {
  gdcm::Trace::SetWarning(warning_);
  gdcm::Trace::SetError(error_);
}

std::string mm(double x) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

}  // namespace endoproto::dicom
