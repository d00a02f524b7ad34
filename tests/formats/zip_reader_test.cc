#include "formats/zip_reader.h"

#include <gtest/gtest.h>

#include <string>

#include "formats/import_error.h"
#include "tests/formats/test_files.h"

namespace pedonav::formats {
namespace {

using testing::contains;

std::string some_csv() {
  std::string text = "time,z,y,x\n";
  for (int i = 0; i < 500; ++i) text += std::to_string(1'000'000 + i) + ",0.5,0.25,0.125\n";
  return text;
}

TEST(ZipReaderTest, ReadsDeflatedAndStoredMembers) {
  for (const bool deflated : {true, false}) {
    const std::string bytes = testing::zip_archive(
        {{"export/Accelerometer.csv", some_csv()}, {"export/", ""}, {"Metadata.csv", "a\n1\n"}},
        deflated);
    EXPECT_TRUE(looks_like_zip(bytes));
    const ZipArchive zip(Source{bytes, deflated ? "deflated.zip" : "stored.zip"});
    ASSERT_EQ(zip.entries().size(), 2U) << "the folder entry is not a file";
    EXPECT_EQ(zip.entries()[0].name, "export/Accelerometer.csv");
    EXPECT_EQ(zip.entries()[0].method, deflated ? 8 : 0);
    EXPECT_EQ(zip.read(zip.entries()[0]), some_csv());
    EXPECT_EQ(zip.read(zip.entries()[1]), "a\n1\n");
  }
}

TEST(ZipReaderTest, RejectsWhatIsNotAZipArchive) {
  const std::string text(100, 'x');
  EXPECT_FALSE(looks_like_zip(text));
  try {
    ZipArchive zip(Source{text, "not.zip"});
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_TRUE(contains(error.what(), "not.zip: no ZIP end of central directory record"));
  }
}

TEST(ZipReaderTest, DetectsACorruptMember) {
  const std::string path = "a.zip";
  std::string bytes = testing::zip_archive({{"A.csv", some_csv()}}, false);
  bytes[40] = bytes[40] == '9' ? '8' : '9';  // inside the member's data
  const ZipArchive zip(Source{bytes, path});
  try {
    zip.read(zip.entries()[0]);
    FAIL() << "expected an ImportError";
  } catch (const ImportError& error) {
    EXPECT_EQ(error.file(), path + ":A.csv");
    EXPECT_TRUE(contains(error.reason(), "CRC-32 mismatch"));
  }
}

TEST(ZipReaderTest, RejectsATruncatedArchive) {
  const std::string bytes = testing::zip_archive({{"A.csv", some_csv()}});
  const std::string truncated = bytes.substr(0, 30) + bytes.substr(bytes.size() - 80);
  EXPECT_THROW(
      {
        const ZipArchive zip(Source{truncated, "a.zip"});
        zip.read(zip.entries().at(0));
      },
      ImportError);
}

}  // namespace
}  // namespace pedonav::formats
