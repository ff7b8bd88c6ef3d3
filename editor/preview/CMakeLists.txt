# What the viewport shows, rendered offscreen: scripts and tests see what the UI shows.
mrfs_module(editor_preview
  SOURCES preview.cpp
  DEPS mrfs_editor_document mrfs_pipeline)
