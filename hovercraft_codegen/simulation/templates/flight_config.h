/* Sizes of the C flight loop, from the layout of the generated C. */
#define FLIGHT_SUBSTEPS {{ substeps }}
#define FLIGHT_PARAMS {{ params }}
{% for name, size in sizes %}
#define FLIGHT_{{ name|upper }} {{ size }}
{% endfor %}
#define FLIGHT_MEASURED { {{- measured|join(", ") -}} }
#define FLIGHT_HEADING {{ heading }}
#define FLIGHT_RATE_COUNT {{ rates|length }}
#define FLIGHT_RATES { {%- for i, rate in rates %}{ {{- i }}, {{ rate -}} }{{ ", " if not loop.last }}{% endfor -%} }
