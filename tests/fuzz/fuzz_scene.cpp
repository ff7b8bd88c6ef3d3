// .mrscene text: any bytes give a scene or an error, never a crash or an exception.
#include "engine/scene/scene_file.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto scene = mrfs::scene::scene_from_json(mrfs::fuzz::as_text(data, size), "fuzz.mrscene", "/");
  if (scene) (void)mrfs::scene::scene_to_json(scene.value());  // what loads, saves
  return 0;
}
