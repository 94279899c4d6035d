// Where the library finds its data (the scenes and robot models) at run time.
#pragma once

#include <string>

namespace pchekov {

// The data folder, which holds scenes/ and models/: $PCHEKOV_DATA_DIR when set and not empty,
// else share/pchekov beside the loaded libpchekov (<libdir>/../share/pchekov), where
// `cmake --install` puts it and where the build tree links it. Not checked for existence.
// Throws pchekov::Error when the library cannot tell where it was loaded from.
std::string DataDir();

// The scene file `name_or_path` names: itself when it is an existing file; else, for a name
// (no '/'), DataDir()/scenes/NAME.xml or DataDir()/scenes/tabletop_NAME.xml, the first that
// exists ("pole" finds tabletop_pole.xml). Throws pchekov::Error naming the name, the folder
// searched and the scenes it holds otherwise.
std::string FindScene(const std::string& name_or_path);

// The default roadmap cache folder of the CLI and the Python module: $PCHEKOV_CACHE_DIR, else
// $XDG_CACHE_HOME/pchekov, else ~/.cache/pchekov (tools/demo.sh and tools/test.sh set
// PCHEKOV_CACHE_DIR to the repository's cache/). Throws pchekov::Error when none is set.
std::string DefaultCacheDir();

}  // namespace pchekov
