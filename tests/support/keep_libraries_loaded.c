/* Preloaded by .ci/sanitize only: dlclose does nothing, so that libraries the Vulkan loader
 * unloads at vkDestroyInstance (the lavapipe driver, the validation layer) stay mapped until
 * the leak check at exit. Unloaded, their static allocations look leaked and their frames
 * cannot be named (LeakSanitizer prints "<unknown module>"); mapped, what their globals still
 * point to is reachable, and anything that really leaks is reported with names. */
int dlclose(void* handle) {
  (void)handle;
  return 0;
}
