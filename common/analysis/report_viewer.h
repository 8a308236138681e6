#pragma once
// The image viewer of the report pages (report.h): JavaScript that the pages embed, configured by a JSON
// block (its format is documented beside the code in report_viewer.cpp).
namespace rsmref::analysis {

extern const char* const kReportViewerJs;

}  // namespace rsmref::analysis
