/* Sizes of the C flight loop, from the layout of the generated C. */
#define FLIGHT_SUBSTEPS {{ substeps }}
#define FLIGHT_PARAMS {{ params }}
{% for name, size in sizes %}
#define FLIGHT_{{ name|upper }} {{ size }}
{% endfor %}
#define FLIGHT_MEASURED { {{- measured|join(", ") -}} }
#define FLIGHT_HEADING {{ heading }}
