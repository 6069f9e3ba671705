# gala::preview: pictures of what gala made (gala-render): contact sheets and MP4 videos
# of an episode's clouds, start-goal pairs before and after normalisation and
# augmentation, a grid of one frame per embodiment. Drawn with gala::render; reads
# datasets through gala::shard and pairs through gala::pairs. No OpenCV of its own.
gala_module(preview REQUIRES render pairs shard geometry core)
gala_add_module(preview
  SOURCES episode_pictures.cpp pair_picture.cpp
  PUBLIC_DEPS gala::render gala::pairs gala::shard gala::geometry gala::core)
