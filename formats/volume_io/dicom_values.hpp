// Reading DICOM attribute values out of a GDCM data set, refusing what is malformed with a
// FormatError naming the file and the attribute. Internal to the DICOM readers.
#pragma once

#include <gdcmDataSet.h>
#include <gdcmTag.h>

#include <optional>
#include <string>
#include <vector>

namespace endoproto::dicom {

// Tags more than one of the readers' files need.
inline const gdcm::Tag kRows(0x0028, 0x0010);
inline const gdcm::Tag kColumns(0x0028, 0x0011);
inline const gdcm::Tag kPixelData(0x7fe0, 0x0010);

// Raw value bytes of an element, or nullopt when absent, empty or not a plain value (a sequence).
std::optional<std::string> raw_value(const gdcm::DataSet& ds, const gdcm::Tag& tag);

// Leading and trailing spaces and NULs (DICOM's padding) removed.
std::string trimmed(std::string s);

// Bytes outside printable ASCII replaced by '?': error messages stay one line of plain text.
std::string printable(std::string s);

// Text of a string element, trimmed; empty when absent.
std::string text_value(const gdcm::DataSet& ds, const gdcm::Tag& tag);

// US element (GDCM hands value bytes over in host order, whatever the file's byte order).
std::optional<unsigned> us_value(const gdcm::DataSet& ds, const gdcm::Tag& tag, const std::string& where,
                                 const std::string& field);

// DS or IS element with exactly `count` backslash-separated finite numbers (nullopt when absent).
std::optional<std::vector<double>> numbers(const gdcm::DataSet& ds, const gdcm::Tag& tag, size_t count,
                                           const std::string& where, const std::string& field);

// A copy of the data set of item `index` (0-based) of sequence `tag`, or nullopt when the sequence
// is absent, empty or shorter.
std::optional<gdcm::DataSet> sequence_item(const gdcm::DataSet& ds, const gdcm::Tag& tag, size_t index = 0);

// Copies of the data sets of every item of sequence `tag` (none when absent).
std::vector<gdcm::DataSet> sequence_items(const gdcm::DataSet& ds, const gdcm::Tag& tag);

// Silences GDCM's messages on stderr while it lives: GDCM warns about what its own image model
// cannot interpret (enhanced multi-frame geometry, modality LUTs), which the readers do not use;
// they report their own errors. GDCM's switches are process-wide.
class QuietGdcm {
 public:
  QuietGdcm();
  ~QuietGdcm();
  QuietGdcm(const QuietGdcm&) = delete;
  QuietGdcm& operator=(const QuietGdcm&) = delete;

 private:
  bool warning_, error_;
};

// A length or position in mm for messages: 4 significant digits.
std::string mm(double x);

}  // namespace endoproto::dicom
