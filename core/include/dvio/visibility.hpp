// SDK interface types must stay visible from plugins built with hidden visibility so that RTTI
// (dynamic_cast across the boundary) and exceptions work.
#pragma once
#include <boost/config.hpp>
#define DVIO_VISIBLE BOOST_SYMBOL_VISIBLE
