// Beside lib/a.h (it exists) and ../lib/a.h (so does it); old::Name was renamed.
//   enum class Made { kUp };  (an example: its names are made up)
int Name();
