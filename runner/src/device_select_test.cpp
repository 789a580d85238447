// choose_device: the --device selector of render, probe and `devices --select`.
#include <gtest/gtest.h>

#include <utility>

#include "engine.hpp"

namespace vkvol {
namespace {

std::vector<DeviceInfo> machine() {
  const auto make = [](std::uint32_t index, std::string name, std::string type, std::string driver,
                       std::string info, std::string api) {
    DeviceInfo device;
    device.index = index;
    device.name = std::move(name);
    device.type = std::move(type);
    device.driver_name = std::move(driver);
    device.driver_info = std::move(info);
    device.api_version = std::move(api);
    return device;
  };
  return {make(0, "NVIDIA H100 80GB HBM3", "discrete-gpu", "NVIDIA", "560.35.03", "1.3.277"),
          make(1, "llvmpipe (LLVM 15.0.6, 256 bits)", "cpu", "llvmpipe", "Mesa 22.3.6", "1.3.230")};
}

std::uint32_t chosen(const std::string& selector) {
  auto result = choose_device(machine(), selector);
  EXPECT_TRUE(result.ok()) << selector << ": " << result.error().message;
  return result.ok() ? result.value() : 99;
}

TEST(ChooseDevice, DefaultIsLavapipeEvenWhenAGpuComesFirst) { EXPECT_EQ(chosen(""), 1u); }

TEST(ChooseDevice, ByIndexDeviceNameDriverNameOrLavapipe) {
  EXPECT_EQ(chosen("0"), 0u);
  EXPECT_EQ(chosen("1"), 1u);
  EXPECT_EQ(chosen("nvidia"), 0u);  // case-insensitive substring of the name
  EXPECT_EQ(chosen("H100"), 0u);
  EXPECT_EQ(chosen("llvmpipe"), 1u);
  EXPECT_EQ(chosen("lavapipe"), 1u);  // Mesa's name for its Vulkan driver on llvmpipe
}

TEST(ChooseDevice, NoSuchDeviceNamesTheSelectorAndWhatThereIs) {
  for (const std::string selector : {"2", "99999999999999999999", "radeon"}) {
    auto result = choose_device(machine(), selector);
    ASSERT_FALSE(result.ok()) << selector;
    EXPECT_NE(result.error().message.find("--device " + selector), std::string::npos);
    EXPECT_NE(result.error().message.find("1: llvmpipe"), std::string::npos);
  }
  auto none = choose_device({}, "");
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().message.find("no Vulkan device"), std::string::npos);
}

TEST(ChooseDevice, WithoutLavapipeTheDefaultIsTheFirstDevice) {
  auto gpus = machine();
  gpus.pop_back();
  auto result = choose_device(gpus, "");
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result.value(), 0u);
}

}  // namespace
}  // namespace vkvol
