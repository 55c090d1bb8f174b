// Test main: prints the seed of the run (MESHSTEER_TEST_SEED, default 42) so that any
// randomised test can be replayed exactly.
#include <gtest/gtest.h>

#include <iostream>

#include "tests/testing/testing.h"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  std::cout << "meshsteer test seed: " << meshsteer::testing::TestSeed()
            << " (set MESHSTEER_TEST_SEED to change)" << std::endl;
  return RUN_ALL_TESTS();
}
