// The message catalogue as the generated C++ sees it: the samples cover every
// .lcm file, each decodes back to itself consuming every byte, and no two types
// share a fingerprint (ardop-spy and lcm-spy name channels by fingerprint).
#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "sample_messages.hpp"

namespace {

using ardop::testing::catalogue_samples;
using ardop::testing::SampleType;

std::set<std::string> lcm_files_in_source_tree() {
  std::set<std::string> names;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(ARDOP_SOURCE_DIR) + "/lcmtypes")) {
    if (entry.path().extension() == ".lcm") names.insert(entry.path().stem().string());
  }
  return names;
}

TEST(Catalogue, EveryLcmFileHasASample) {
  std::set<std::string> sampled;
  for (const SampleType& sample : catalogue_samples()) sampled.insert(sample.name);
  EXPECT_EQ(sampled, lcm_files_in_source_tree())
      << "re-run cmake after adding an .lcm file, and add its fill_sample()";
  EXPECT_EQ(catalogue_samples().size(), static_cast<size_t>(ARDOP_CATALOGUE_TYPE_COUNT));
}

TEST(Catalogue, EverySampleDecodesToItselfConsumingEveryByte) {
  for (const SampleType& sample : catalogue_samples()) {
    std::vector<uint8_t> reencoded;
    ASSERT_TRUE(
        sample.decode_and_reencode(sample.encoded.data(), sample.encoded.size(), &reencoded))
        << sample.name;
    EXPECT_EQ(reencoded, sample.encoded) << sample.name;
  }
}

TEST(Catalogue, TruncatedOrWrongTypeMessageIsRejected) {
  for (const SampleType& sample : catalogue_samples()) {
    std::vector<uint8_t> reencoded;
    EXPECT_FALSE(
        sample.decode_and_reencode(sample.encoded.data(), sample.encoded.size() - 1, &reencoded))
        << sample.name << " accepted a truncated message";
    std::vector<uint8_t> wrong_fingerprint = sample.encoded;
    wrong_fingerprint[7] ^= 0x01;
    EXPECT_FALSE(
        sample.decode_and_reencode(wrong_fingerprint.data(), wrong_fingerprint.size(), &reencoded))
        << sample.name << " accepted a message with another fingerprint";
  }
}

TEST(Catalogue, FingerprintsAreDistinct) {
  std::set<uint64_t> fingerprints;
  for (const SampleType& sample : catalogue_samples()) {
    EXPECT_TRUE(fingerprints.insert(sample.fingerprint).second)
        << sample.name << " shares its fingerprint with another type";
  }
}

}  // namespace
