# The evaluations and benchmarks (`mrfs eval ...`, `mrfs bench ...`): they drive the product
# path in runtime/pipeline; the pipeline never uses them.
mrfs_module(eval
  SOURCES render_eval.cpp mix_eval.cpp display_eval.cpp motion_eval.cpp capture_bench.cpp
    run_bench.cpp
  DEPS mrfs_pipeline
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
