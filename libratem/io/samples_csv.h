#pragma once

#include <map>
#include <ostream>
#include <string>

#include "common/samples.h"
#include "io/lines.h"
#include "scan/geometry.h"

namespace ratem::io {

// Reads a samples file (plain or gzip): header `t,modality,v0,...,v{k-1}`,
// then one row per sample: t (finite seconds, rows in time order), a modality
// name (1 to 32 characters of [A-Za-z0-9_.-]) and 1 to k finite values; every
// row of one modality has the same number of values. Empty trailing fields
// (padding to k) and blank lines are ignored; fields may be padded with
// spaces. Modalities are listed in order of first appearance; samples have no
// pose. Throws LogError "file:line: problem" for any violation, LogError as
// ReadLines does.
ratem::SampleStream ReadSamplesCsv(const std::string& path);

// Writes `stream` in the format ReadSamplesCsv reads, k the largest dimension,
// numbers in their shortest exact form. Poses, the skipped count and
// modalities without samples are not written. Throws std::invalid_argument,
// before writing anything, for a stream that could not be read back: a
// modality index out of range, an invalid name, a sample without values, a
// non-finite number, times out of order, or dimensions differing within a
// modality.
void WriteSamplesCsv(const ratem::SampleStream& stream, std::ostream& out);

// Reads a beam geometry file: header
// `modality,first_angle_deg,increment_deg,max_range_m`, then one row per
// modality (each at most once, a valid name) whose range scans have that
// geometry (scan::Geometry; angles in degrees). Throws LogError
// "file:line: problem" for a bad header, name, number or geometry
// (scan::GeometryProblem for one beam, so any count of beams the increment
// allows), LogError as ReadLines does.
std::map<std::string, scan::Geometry> ReadGeometryCsv(const std::string& path);

// Writes `geometry` in the format ReadGeometryCsv reads, numbers in their
// shortest exact form (an angle read back may differ in its last bit).
void WriteGeometryCsv(const std::map<std::string, scan::Geometry>& geometry, std::ostream& out);

// Reads the UCI wall-following sonar file (plain or gzip): header
// `S1,...,S24,OUTPUT`, then rows of 24 finite non-negative ranges and a
// non-empty navigation label (ignored). No timestamps: the k-th sample
// (from 0) is at t = k / rate_hz. One modality, `modality`; values the 24
// ranges; no pose. Blank lines are ignored. Throws LogError "file:line:
// problem" for a bad header or row, LogError as ReadLines does, and
// std::invalid_argument for an invalid modality name or a rate that is not
// finite and positive.
ratem::SampleStream ReadUciSonar(const std::string& path, const std::string& modality,
                                 double rate_hz);

}  // namespace ratem::io
