#include "runtime/app/cli.h"

#include <algorithm>
#include <cstdio>
#include <map>

#include <CLI/CLI.hpp>

namespace mrfs::app {
namespace {

using Options = std::vector<OptionSpec>;

Options operator+(Options a, const Options& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// The lens schedule (rig_commands.cpp: schedule_from_args), for the verbs that drive the lens.
const Options schedule_options = {
    {"--focus", "D1,D2,...", "focus distances of a sweep, diopters"},
    {"--fps", "F", "sweeps' frame rate"},
    {"--exposure-ms", "T", "exposure per frame, ms"},
    {"--response-ms", "T", "the lens's response time, ms"},
    {"--calibration", "FILE", "response time from a calibrate lens result"},
    {"--lens-model", "M", "delay|first_order|second_order"},
    {"--trigger-phase-ms", "T", "trigger phase after the drive step, ms"},
    {"--schedule", "FILE", "a schedule.json instead of the options above"},
};

// PatchMatch's settings (main.cpp: parse_patchmatch), for the motion eval and bench.
const Options patchmatch_options = {
    {"--patch-size", "N", "PatchMatch patch (default 13)"},
    {"--patch-stride", "N", "compare every N-th row and column of a patch (default 2)"},
    {"--sparse-min-width", "W", "the stride applies on levels at least W px wide (default 512)"},
    {"--refine-steps", "N", "PatchMatch steps on each finer level (default 6)"},
    {"--pyramid-levels", "N", "PatchMatch pyramid levels (default 8)"},
};

const Options run_options = {
    {"--source", "S", "aravis:ID[,ID2] | playback:DIR | synthetic:SCENE (default: the scene's CaptureBackground)"},
    {"--gaze", "G", "fixed:D | sim:D[,BIAS,NOISE] | trace:FILE | pupil:HOST[:PORT]"},
    {"--sink", "K", "files[:DIR] | null | window | window:headset[:M0,M1,...]"},
    {"--out", "DIR", "where run.json (and the files sink's frames) go"},
    {"--frames", "N", "frames to run"},
    {"--duration", "S", "seconds to run"},
    {"--stats", "FILE", "where run.json goes"},
    {"--size", "WxH", "processing size (default: 1024x602 on a GPU, 256x150 on lavapipe)"},
    {"--motion", "M", "patchmatch|dis|farneback|none"},
    {"--watch", "DIR", "a deploy target: swap in the bundles deployed there between frames"},
    {"--display-lens", "L", "sim | optotune:PORT"},
    {"--unpaced", "", "capture as fast as it can instead of at the source's pace"},
    {"--serial", "", "capture and process in turn, on one thread"},
    {"--accum-grid", "N", "synthetic source: views per side of its ground truth"},
};

std::vector<VerbSpec> make_specs() {
  return {
      {"run", "<scene.mrscene | bundle dir>",
       "The headset loop: per frame and eye, the newest captured stack (capture runs on its own "
       "thread) -> motion compensation -> gaze (display volume) -> focal-stack render and mix -> "
       "decomposition -> sink. Prints a live status line; writes run.json. Ctrl-C, SIGTERM or "
       "closing a window ends it after the current frame.",
       run_options + schedule_options},
      {"bundle", "<scene.mrscene>",
       "The scene and every file it references, with manifest.json (sizes and SHA-256).",
       {{"--out", "DIR", "the bundle folder to write"}}},
      {"deploy", "<scene.mrscene | bundle dir>",
       "Copies a bundle to the headset, verifies it there, and makes it `current`.",
       {{"--to", "TARGET", "a folder or ssh://[user@]host[:port]/dir"}}},
      {"bench run", "[<scene.mrscene>]",
       "The loop on a synthetic capture (content/synthetic/moving_desk), pipelined and serial, "
       "at 1024x602 and 256x150: fps, per-stage ms, latency, as JSON.",
       Options{{"--json", "FILE", "where the JSON goes (also printed)"},
               {"--sizes", "WxH,...", "sizes to run at"}} +
           run_options + schedule_options},
      {"play", "<scene.mrscene>",
       "Renders each eye's virtual content over a frame of the scene's recorded capture and "
       "writes the composite, render, alpha and depth images, the capture's and the rendered "
       "focal stacks and, with a DisplayLayout, the layered-display panels, with play.json.",
       {{"--out", "DIR", "the output folder (required)"},
        {"--frame", "N", "capture frame (default 0)"},
        {"--size", "WxH", "output size (default: the rig camera's)"},
        {"--motion", "M", "patchmatch|dis|farneback|none (default: patchmatch for several sweeps)"}}},
      {"scene import", "<model.gltf|.glb>",
       "Adds the model's node hierarchy to the scene (creating the scene if it does not exist).",
       {{"--into", "SCENE", "the .mrscene to add to (required)"},
        {"--name", "NAME", "the new root's name"}}},
      {"capture import", "<folder of stills>",
       "Turns a focal sweep of still images into a capture folder (capture.json + EXR frames).",
       {{"--focus-range", "FIRST:LAST", "diopters of the first and last still (required)"},
        {"--out", "DIR", "the capture folder (required)"},
        {"--order", "O", "natural|name|list:FILE (default natural)"},
        {"--fps", "F", "frame rate the stills were taken at"},
        {"--exposure-ms", "T", "exposure per still, ms"}}},
      {"bench raster", "<scene.mrscene>",
       "GPU time of the raster pass (timestamp queries), median over N frames, as JSON.",
       {{"--json", "FILE", "where the JSON goes"},
        {"--frames", "N", "frames timed"},
        {"--size", "WxH", "view size (default 1024x602)"}}},
      {"bench render", "[<scene.mrscene>]",
       "Focal-stack rendering per method (ddc; five and stereo with the sorted, naive and spans "
       "filters): median GPU time of each stage and peak GPU memory, as JSON. Default scene "
       "content/eval/scene_a_slats.mrscene; 1024x602, 7 focal images.",
       {{"--json", "FILE", "where the JSON goes"},
        {"--frames", "N", "frames timed per method"},
        {"--size", "WxH", "stack size"},
        {"--focal-images", "N", "focal images"},
        {"--methods", "LIST", "the methods to time, by their JSON names (default all: ddc, "
                              "five_sorted, five_naive, five_spans, stereo_sorted, "
                              "stereo_naive, stereo_spans)"}}},
      {"bench decompose", "[<scene.mrscene>]",
       "Layered-display decomposition times for 2L-0.6D, 3L-0.6D and 3L-1.2D: median GPU "
       "precompute and per-iteration time of SART and weighted SART, and the fourier solve's "
       "CPU time, as JSON. 1024x602.",
       {{"--json", "FILE", "where the JSON goes"},
        {"--size", "WxH", "stack size"},
        {"--iterations", "N", "iterations timed"},
        {"--runs", "N", "runs per measurement"}}},
      {"eval render", "[<scene.mrscene>...]",
       "Table 1 of the paper: PSNR/SSIM of DDC, five and stereo against the accumulation-buffer "
       "ground truth, all composited over the scene's capture, and their GPU times. Default "
       "scenes: content/eval/scene_*; 1024x602, 7 focal images over 4-0.67 D.",
       {{"--json", "FILE", "where the JSON goes"},
        {"--report", "DIR", "report.md and crops per scene"},
        {"--size", "WxH", "stack size"},
        {"--focal-images", "N", "focal images"},
        {"--focus-range", "NEAR:FAR", "diopters"},
        {"--accum-grid", "N", "ground truth views per side of the aperture (default 31)"},
        {"--timing-runs", "N", "runs per timed method, medians reported (default 3)"}}},
      {"display", "<capture dir | stack.exr>",
       "Decomposes the focal stack onto the panels of a layered display whose volume follows "
       "the gaze, frame by frame; writes the panels, what the eye sees, frames.json and "
       "display.json.",
       {{"--out", "DIR", "the output folder (required)"},
        {"--vergence", "D", "a fixed vergence"},
        {"--gaze", "FILE", "a Pupil Player gaze_positions.csv or a t_s,vergence_D CSV"},
        {"--layout", "FILE", "a display layout JSON"},
        {"--solver", "S", "weighted_sart|sart|fourier"},
        {"--iterations", "N", "solver iterations"},
        {"--frames", "N", "frames to show"},
        {"--fps", "F", "display rate (default 30)"},
        {"--perceive", "D1,D2,...", "also write the image perceived focused at these"}}},
      {"eval decompose", "[<scene.mrscene>]",
       "Fig. 10 and Table 2: PSNR/SSIM of the perceived images against the target focal images "
       "per iteration of SART and weighted SART (and the fourier solver), and precompute / "
       "iteration times. Default scene content/eval/scene_a_slats.mrscene, 1024x602.",
       {{"--json", "FILE", "where the JSON goes"},
        {"--report", "DIR", "report and plots"},
        {"--size", "WxH", "stack size"},
        {"--iterations", "N", "iterations (default 100)"},
        {"--vergence", "D", "vergence (default 2.0)"},
        {"--tracker-error", "D", "tracker error (default 0.3)"},
        {"--timing-runs", "N", "runs per timing"}}},
      {"eval display", "[<scene.mrscene>...]",
       "Fig. 11: perceived contrast of gratings against the volume's offset from the vergence "
       "and over a tracker error, per display; PSNR/SSIM of the perceived image for tracker "
       "errors 0.1-0.6 D.",
       {{"--json", "FILE", "where the JSON goes"},
        {"--report", "DIR", "report and plots"},
        {"--size", "WxH", "stack size"},
        {"--iterations", "N", "iterations on the scenes (default 4)"},
        {"--grating-iterations", "N", "iterations on the gratings (default 20)"},
        {"--vergence", "D", "vergence"},
        {"--max-cpd", "N", "highest grating frequency, cycles per degree"},
        {"--offset-step", "D", "step of the volume offset"}}},
      {"eval motion", "[<scene.mrscene>...]",
       "Fig. 8: synthetic focal stack videos per number of focal images and interval; PSNR/SSIM "
       "of every method's compensated images against the ground truth; the keyboard sweep "
       "shaken per frame; time per stack. 256x150 default.",
       Options{{"--json", "FILE", "where the JSON goes"},
               {"--report", "DIR", "report and plots"},
               {"--size", "WxH", "stack size"},
               {"--focal-images", "2,3,5,7", "focal images per stack"},
               {"--intervals", "0.1,...", "sweep intervals, diopters"},
               {"--stacks", "N", "stacks per condition"},
               {"--accum-grid", "N", "ground truth views per side"},
               {"--methods", "M,...", "none,patchmatch,dis,farneback"},
               {"--keyboard", "DIR", "the keyboard sweep"},
               {"--timing-sizes", "WxH,...", "sizes timed"}} +
           patchmatch_options},
      {"bench motion", "",
       "PatchMatch compensation's GPU time per stack (flow, concatenation, remap), 1024x602.",
       Options{{"--json", "FILE", "where the JSON goes"},
               {"--size", "WxH", "stack size"},
               {"--focal-images", "2,3,5,7", "focal images per stack"},
               {"--keyboard", "DIR", "the keyboard sweep"}} +
           patchmatch_options},
      {"eval mix", "[<mix_scene.mrscene>...]",
       "Paper section 5.2: each mixing method against the accumulation ground truth of real and "
       "virtual content together, PSNR/SSIM over the image and the interaction region, and the "
       "depth-from-focus error. Default scenes content/eval/mix_*; 1024x602.",
       {{"--json", "FILE", "where the JSON goes"},
        {"--report", "DIR", "report and crops"},
        {"--size", "WxH", "stack size"},
        {"--focal-images", "N", "focal images"},
        {"--accum-grid", "N", "ground truth views per side (default 15)"}}},
      {"bench mix", "[<mix_scene.mrscene>]",
       "Median GPU ms per frame of depth from focus, the mixing pass and the sorted filter, "
       "1024x602, 7 focal images. Default scene content/eval/mix_a_post.mrscene.",
       {{"--json", "FILE", "where the JSON goes"},
        {"--size", "WxH", "stack size"},
        {"--focal-images", "N", "focal images"},
        {"--runs", "N", "runs timed"}}},
      {"record", "",
       "Records a capture folder frame by frame (each EXR whole before capture.json lists it), "
       "tagged with the lens schedule's focus distances. synthetic: films the scene through the "
       "lens model and writes each stack's ground truth into <dir>/ground_truth/.",
       Options{{"--source", "S", "aravis:ID | synthetic:SCENE (required)"},
               {"--frames", "N", "frames to record (required)"},
               {"--out", "DIR", "the capture folder (required)"},
               {"--size", "WxH", "frame size"},
               {"--pixel-format", "F", "Mono8|Mono16|BayerRG8|RGB8"},
               {"--gain-db", "G", "camera gain"},
               {"--trigger", "T", "Line0|free"},
               {"--accum-grid", "N", "synthetic: ground truth views per side"},
               {"--exposure-samples", "N", "synthetic: samples over the exposure"},
               {"--no-ground-truth", "", "synthetic: no ground truth images"}} +
           schedule_options},
      {"calibrate lens", "",
       "Lens response time from laser-line images over a trigger-phase sweep (phase in the file "
       "name or phases.csv); prints \"response time: <t> ms\" and writes the calibration and its "
       "plot.",
       {{"--images", "DIR", "the laser-line images"},
        {"--simulate", "", "make the images from a simulated lens instead"},
        {"--response-ms", "T", "simulate: the lens's response time"},
        {"--noise", "S", "simulate: image noise"},
        {"--phases", "A:B:STEP", "simulate: trigger phases, ms"},
        {"--save-images", "DIR", "simulate: keep the images"},
        {"--out", "FILE", "calibration.json"}}},
      {"signal", "",
       "The lens drive s(t), lens response and trigger: schedule.json, signal.csv, drive.bin and "
       "trigger.bin (int16 DAC codes), signal.png; --upload sends them to a SCPI generator.",
       Options{{"--out", "DIR", "the output folder (required)"},
               {"--rate", "HZ", "samples per second"},
               {"--duration", "S", "seconds of signal"},
               {"--full-scale-V", "V", "the DAC's full scale"},
               {"--upload", "HOST[:PORT]", "a SCPI signal generator"}} +
           schedule_options},
      {"bench capture", "",
       "fps and dropped frames through Aravis's fake GigE camera (1024x602, 30 Hz), recorded "
       "through the disk queue, and the write/read throughput of stored frames (float and 8-bit), "
       "as JSON.",
       {{"--json", "FILE", "where the JSON goes"},
        {"--size", "WxH", "frame size"},
        {"--fps", "F", "frame rate"},
        {"--frames", "N", "frames"}}},
  };
}

int edit_distance(const std::string& a, const std::string& b) {
  std::vector<int> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = int(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    int diagonal = row[0];
    row[0] = int(i);
    for (size_t j = 1; j <= b.size(); ++j) {
      const int up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string verb_line(const VerbSpec& v) {
  std::string line = "mrfs " + v.verb;
  if (!v.positionals.empty()) line += " " + v.positionals;
  return line;
}
}  // namespace

const std::vector<VerbSpec>& verb_specs() {
  static const std::vector<VerbSpec> specs = make_specs();
  return specs;
}

const VerbSpec* find_verb(int argc, char** argv) {
  if (argc < 2) return nullptr;
  const std::string one = argv[1], two = argc > 2 ? one + " " + argv[2] : "";
  for (const VerbSpec& v : verb_specs())
    if (v.verb == one || (!two.empty() && v.verb == two)) return &v;
  return nullptr;
}

std::string usage_text() {
  std::string out = "mrfs: video see-through mixed reality with focus cues\n\nusage:\n";
  // Words appended to `out`, wrapped before `width` columns onto lines that start `indent`.
  auto wrapped = [](const std::vector<std::string>& words, const std::string& first,
                    const std::string& indent, size_t width) {
    std::string text = first;
    size_t column = first.size();
    for (const std::string& w : words) {
      if (column + 1 + w.size() > width) {
        text += "\n" + indent;
        column = indent.size();
      } else {
        text += " ";
        ++column;
      }
      text += w;
      column += w.size();
    }
    return text + "\n";
  };
  for (const VerbSpec& v : verb_specs()) {
    std::vector<std::string> options;
    for (const OptionSpec& o : v.options)
      options.push_back("[" + o.name + (o.value.empty() ? "" : " " + o.value) + "]");
    out += wrapped(options, "  " + verb_line(v), "      ", 96);
    std::vector<std::string> words;
    for (size_t start = 0; start < v.description.size();) {
      const size_t end = std::min(v.description.find(' ', start), v.description.size());
      words.push_back(v.description.substr(start, end - start));
      start = end + 1;
    }
    out += wrapped(words, "     ", "      ", 92);
  }
  out += "\n`mrfs <verb> --help` lists a verb's options. mrfs --version prints the version.\n"
         "Exit codes: 0 done, 1 failed, 2 usage (an unknown verb or option, a missing value).\n"
         "environment: MRFS_VALIDATION=1 enables the Vulkan validation layers.\n";
  return out;
}

std::string closest_option(const std::string& unknown, const std::vector<OptionSpec>& known) {
  std::string best;
  int best_distance = 0;
  for (const OptionSpec& o : known) {
    const int d = edit_distance(unknown, o.name);
    if (best.empty() || d < best_distance) {
      best = o.name;
      best_distance = d;
    }
  }
  // A slip: a few letters off, relative to the name's length.
  return !best.empty() && best_distance <= std::max<int>(2, int(unknown.size()) / 3) ? best : "";
}

std::variant<Args, int> parse_verb_args(const VerbSpec& spec, int argc, char** argv) {
  const int words = int(std::count(spec.verb.begin(), spec.verb.end(), ' ')) + 1;
  CLI::App app(spec.description, "mrfs " + spec.verb);
  app.allow_extras(true);  // unknown options get our error, with the closest valid one
  std::vector<std::string> positional;
  if (!spec.positionals.empty()) app.add_option("arguments", positional, spec.positionals);
  std::map<std::string, std::string> values;
  std::map<std::string, CLI::Option*> added;
  for (const OptionSpec& o : spec.options) {
    if (o.value.empty()) {
      added[o.name] = app.add_flag(o.name, o.help);
    } else {
      added[o.name] = app.add_option(o.name, values[o.name], o.help)
                          ->type_name(o.value)
                          ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    }
  }
  // CLI11 reads argv from index 1: hand it the verb's last word as the program name.
  try {
    app.parse(argc - words, argv + words);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "mrfs %s: %s\n(mrfs %s --help lists its options)\n", spec.verb.c_str(),
                 e.what(), spec.verb.c_str());
    return 2;
  }
  for (const std::string& extra : app.remaining()) {
    std::string message = "'" + extra + "' is not an option of mrfs " + spec.verb;
    if (extra.rfind("-", 0) == 0) {
      const std::string name = extra.substr(0, extra.find('='));
      if (const std::string near = closest_option(name, spec.options); !near.empty())
        message += "; did you mean " + near + "?";
    } else if (spec.positionals.empty()) {
      message = "it takes no positional arguments, not '" + extra + "'";
    }
    std::fprintf(stderr, "mrfs %s: %s\n(mrfs %s --help lists its options)\n", spec.verb.c_str(),
                 message.c_str(), spec.verb.c_str());
    return 2;
  }
  Args a;
  a.positional = positional;
  for (const OptionSpec& o : spec.options) {
    if (added[o.name]->count() == 0) continue;
    if (o.value.empty()) a.flags.insert(o.name);
    else a.options[o.name] = values[o.name];
  }
  return a;
}

}  // namespace mrfs::app
