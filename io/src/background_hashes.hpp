// The io library's count of running background hashes (BackgroundSha256),
// which RunInGuardedChildren waits on before it forks.
#pragma once

namespace calib::io::detail {

// Blocks until no BackgroundSha256 thread is running.
void WaitForBackgroundHashes();

}  // namespace calib::io::detail
