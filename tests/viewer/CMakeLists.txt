# The browser viewer (web/) in a real headless Chromium driven through chromedriver, against a
# real lfserver; pixels compared with lfrender's. Needs Debian's chromium and chromium-driver
# (scripts/install-deps).
lf_add_test(viewer SOURCES viewer_test.cpp webdriver.cpp
  DEPS lf::testing_server lf::dataset lf::render lf::codec lf::asio nlohmann_json::nlohmann_json)
add_dependencies(test_viewer lfserver lfgen lfrender viewer_files)
