// DICOM data elements for the tests' and the fuzz corpus' fixtures, written with GDCM element by
// element (so that the fixture, not GDCM's image model, decides every attribute).
#pragma once

#include <gdcmDataElement.h>
#include <gdcmDataSet.h>
#include <gdcmItem.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmTag.h>
#include <gdcmVR.h>

#include <cstdint>
#include <string>
#include <vector>

namespace endoproto::testing {

// A string element (DS, IS, UI, ...), padded to the even length DICOM requires.
inline gdcm::DataElement dicom_text(std::uint16_t group, std::uint16_t element, gdcm::VR vr, std::string value) {
  if (value.size() % 2) value += (vr == gdcm::VR::UI ? '\0' : ' ');
  gdcm::DataElement de(gdcm::Tag(group, element));
  de.SetVR(vr);
  de.SetByteValue(value.data(), static_cast<std::uint32_t>(value.size()));
  return de;
}

// A sequence of undefined length holding one item (of undefined length) per data set.
inline gdcm::DataElement dicom_sequence(std::uint16_t group, std::uint16_t element,
                                        const std::vector<gdcm::DataSet>& items) {
  gdcm::SmartPointer<gdcm::SequenceOfItems> sq = new gdcm::SequenceOfItems;
  sq->SetLengthToUndefined();
  for (const gdcm::DataSet& ds : items) {
    gdcm::Item item;
    item.SetVLToUndefined();
    item.SetNestedDataSet(ds);
    sq->AddItem(item);
  }
  gdcm::DataElement de(gdcm::Tag(group, element));
  de.SetVR(gdcm::VR::SQ);
  de.SetValue(*sq);
  de.SetVLToUndefined();
  return de;
}

}  // namespace endoproto::testing
